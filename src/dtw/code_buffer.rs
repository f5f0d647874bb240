//! Storage of the traceback codes, kept by each thread for its next programme.
//!
//! A full-matrix programme writes one code per window cell: 42 MB for 7000 × 5950 frames. A fresh
//! allocation of that size is mapped page by page as the strips first touch it, and the operating system
//! zeroes every page it maps; measured with `perf` on this kernel, that zeroing (`clear_page_erms`) took 30 %
//! of a one-core 7000 × 5950 classic DTW. So the block a programme used goes back to its thread when the
//! programme ends ([`KEPT`], one block per thread of at most [`RETAINED_BYTES`]), and the thread's next
//! programme that fits in it writes its codes there. Every code the traceback reads is written by the
//! strips first, so the old contents never show.

use std::alloc::Layout;
use std::cell::Cell;
use std::marker::PhantomData;
use std::ptr::NonNull;

use super::max_run::PackedCode;
use crate::{Result, StylewarpError};

/// Largest block a thread keeps after its programme ends (64 MiB: the full matrix of 8000 × 8000 frames
/// with one-byte codes); a larger one is returned to the allocator at once.
pub(crate) const RETAINED_BYTES: usize = 64 << 20;

/// Alignment of every block: enough for any code type, and a cache line.
const ALIGN: usize = 64;

thread_local! {
    /// The block this thread's last programme used, if it was small enough to keep.
    static KEPT: Cell<Option<Block>> = const { Cell::new(None) };
}

/// One allocation of `bytes` bytes (a multiple of nothing in particular), aligned to [`ALIGN`].
struct Block {
    ptr: NonNull<u8>,
    bytes: usize,
}

impl Block {
    /// A new block of at least one byte, zeroed (large ones lazily, by the system); `None` if the allocator
    /// refuses.
    fn allocate(bytes: usize) -> Option<Block> {
        let layout = Layout::from_size_align(bytes.max(1), ALIGN).ok()?;
        // SAFETY: the layout has a non-zero size.
        let ptr = NonNull::new(unsafe { std::alloc::alloc_zeroed(layout) })?;
        #[cfg(target_os = "linux")]
        advise_huge_pages(ptr.as_ptr(), layout.size());
        Some(Block {
            ptr,
            bytes: layout.size(),
        })
    }
}

impl Drop for Block {
    fn drop(&mut self) {
        // SAFETY: `ptr` was allocated in `Block::allocate` with exactly this layout (it was valid then).
        unsafe {
            std::alloc::dealloc(
                self.ptr.as_ptr(),
                Layout::from_size_align_unchecked(self.bytes, ALIGN),
            )
        };
    }
}

// SAFETY: a `Block` owns its allocation exclusively; moving it to another thread moves that ownership.
unsafe impl Send for Block {}

/// `len` traceback codes in a block taken from the calling thread ([`KEPT`]) or freshly allocated. The
/// codes hold arbitrary values (zero in a fresh block, a previous programme's codes in a kept one) until
/// the strips write them. Dereferences to `[C]`; dropping it gives the block back to the thread it is
/// dropped on.
pub(crate) struct CodeBuffer<C: PackedCode> {
    block: Option<Block>,
    len: usize,
    codes: PhantomData<C>,
}

impl<C: PackedCode> CodeBuffer<C> {
    /// Room for `len` codes; `Err(OutOfMemory)` if the allocator refuses it.
    pub(crate) fn new(len: usize) -> Result<CodeBuffer<C>> {
        let bytes = len.checked_mul(std::mem::size_of::<C>());
        let refused = || StylewarpError::OutOfMemory {
            what: "the traceback codes".to_string(),
            needed: bytes.unwrap_or(usize::MAX),
        };
        let bytes = bytes.ok_or_else(refused)?;
        let kept = KEPT.try_with(Cell::take).ok().flatten();
        let block = match kept {
            Some(block) if block.bytes >= bytes => block,
            // Too small: released before the new one is allocated, so the two never coexist.
            _ => Block::allocate(bytes).ok_or_else(refused)?,
        };
        Ok(CodeBuffer {
            block: Some(block),
            len,
            codes: PhantomData,
        })
    }
}

impl<C: PackedCode> std::ops::Deref for CodeBuffer<C> {
    type Target = [C];
    fn deref(&self) -> &[C] {
        let block = self
            .block
            .as_ref()
            .expect("a code buffer owns its block until dropped");
        // SAFETY: the block holds at least `len · size_of::<C>()` bytes, aligned for `C` (ALIGN is a multiple
        // of every code type's alignment), and every bit pattern is a valid `C` (`PackedCode`'s contract), so
        // all `len` values are initialised whatever the block held before.
        unsafe { std::slice::from_raw_parts(block.ptr.as_ptr().cast::<C>(), self.len) }
    }
}

impl<C: PackedCode> std::ops::DerefMut for CodeBuffer<C> {
    fn deref_mut(&mut self) -> &mut [C] {
        let block = self
            .block
            .as_mut()
            .expect("a code buffer owns its block until dropped");
        // SAFETY: as in `deref`; `&mut self` makes the access exclusive.
        unsafe { std::slice::from_raw_parts_mut(block.ptr.as_ptr().cast::<C>(), self.len) }
    }
}

impl<C: PackedCode> Drop for CodeBuffer<C> {
    fn drop(&mut self) {
        let Some(block) = self.block.take() else {
            return;
        };
        if block.bytes > RETAINED_BYTES {
            return;
        }
        // Keep the larger of this block and one a nested programme may have left; during the thread's
        // teardown (`try_with` fails) the block is simply freed.
        let _ = KEPT.try_with(|kept| {
            let other = kept.take();
            kept.set(match other {
                Some(other) if other.bytes > block.bytes => Some(other),
                _ => Some(block),
            });
        });
    }
}

/// Asks the kernel to back the whole 2 MiB pages inside `bytes` bytes from `start` with huge pages.
#[cfg(target_os = "linux")]
fn advise_huge_pages(start: *mut u8, bytes: usize) {
    const HUGE: usize = 2 << 20;
    let from = (start as usize).next_multiple_of(HUGE);
    let to = (start as usize + bytes) / HUGE * HUGE;
    if to > from {
        // SAFETY: `madvise` only advises the kernel about pages of the allocation just made (`from..to` lies
        // inside it); it changes neither contents nor mappings, and a failure is harmless.
        unsafe { libc::madvise(from as *mut libc::c_void, to - from, libc::MADV_HUGEPAGE) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The address of a buffer's first code.
    fn address<C: PackedCode>(buffer: &CodeBuffer<C>) -> usize {
        buffer.as_ptr() as usize
    }

    #[test]
    fn a_thread_reuses_its_block_for_a_programme_that_fits() {
        let first = CodeBuffer::<u8>::new(10_000).unwrap();
        let at = address(&first);
        drop(first);
        let mut second = CodeBuffer::<u16>::new(3_000).unwrap();
        assert_eq!(address(&second), at, "the kept block is reused");
        second[2_999] = 7;
        assert_eq!(second.len(), 3_000);
        drop(second);
        // A programme that does not fit gets a new block, the kept one is released first.
        let big = CodeBuffer::<u32>::new(100_000).unwrap();
        assert_eq!(big.len(), 100_000);
        assert!(big.iter().all(|&c| c == 0), "a fresh block is zeroed");
    }

    #[test]
    fn blocks_above_the_retention_limit_are_not_kept() {
        drop(CodeBuffer::<u8>::new(RETAINED_BYTES + 1).unwrap());
        assert!(KEPT.with(|kept| {
            let block = kept.take();
            let none = block.is_none();
            kept.set(block);
            none
        }));
    }

    #[test]
    fn an_impossible_size_is_out_of_memory() {
        match CodeBuffer::<u64>::new(usize::MAX / 4) {
            Err(StylewarpError::OutOfMemory { needed, .. }) => assert_eq!(needed, usize::MAX),
            Err(other) => panic!("unexpected error {other}"),
            Ok(_) => panic!("an impossible buffer was allocated"),
        }
    }
}
