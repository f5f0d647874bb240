//! Buffers kept for the process's next programmes: the traceback codes and the copies of the series.
//!
//! A full-matrix programme writes one code per window cell: 42 MB for 7000 × 5950 frames. A fresh
//! allocation of that size is mapped page by page as the strips first touch it, and the operating system
//! zeroes every page it maps; measured with `perf` on this kernel, that zeroing (`clear_page_erms`) took 30 %
//! of a one-core 7000 × 5950 classic DTW. Smaller buffers pay the same on every call: glibc hands the top of
//! its heap back to the system when a call frees more than 128 KiB there, so the next call's copies of the
//! series (a few hundred kB for thousands of frames) are faulted in again — a quarter of a narrow banded
//! DTW over 7000 frames. So the buffers a programme used are kept when the programme ends (in [`KEPT`],
//! shared by the process's threads: a Python call runs on a thread of its own), up to [`RETAINED_BYTES`] in
//! all, and a later programme whose buffer fits one of the kept blocks uses it. A kept block holds whatever
//! its last user wrote: every code the traceback reads is written by the strips first, and the series
//! copies are written whole before they are read, so the old contents never show.

use std::alloc::Layout;
use std::marker::PhantomData;
use std::ptr::NonNull;
use std::sync::{Mutex, PoisonError};

use crate::{Result, StylewarpError};

/// Bytes of the blocks kept between programmes, at most (64 MiB: the full matrix of 8000 × 8000 frames with
/// one-byte codes). A larger block is returned to the allocator when its programme ends.
pub(crate) const RETAINED_BYTES: usize = 64 << 20;

/// Alignment of every block: enough for any element type (at most 8 bytes), and no more than the system
/// allocator's own, so that `alloc_zeroed` is `calloc`, which maps a large block as lazily zeroed pages. A
/// larger alignment makes it allocate and `memset` the whole block up front: seconds for the gigabytes of a
/// large programme, before the first strip can read the cancel flag.
const ALIGN: usize = 16;

/// A request takes a kept block at most this many times its size.
const LARGEST_FIT: usize = 4;

/// Blocks smaller than this (64 KiB) are neither kept nor looked for: the allocator serves them from its
/// free lists without touching the system, while thousands of them (a subsequence search runs one small
/// programme per candidate) would make every look-up in the pool a long scan.
const SMALLEST_KEPT: usize = 64 << 10;

/// The most blocks kept at once (the smallest go first).
const MOST_BLOCKS: usize = 32;

/// Element types of a kept buffer.
///
/// # Safety
/// Every bit pattern must be a valid value of the type (a kept block holds whatever its last user wrote),
/// and its alignment at most [`ALIGN`].
pub(crate) unsafe trait AnyBits: Copy + Send + Sync {}

// SAFETY: plain integers and floats: every bit pattern is a value, alignment ≤ 8.
unsafe impl AnyBits for u8 {}
// SAFETY: as for u8.
unsafe impl AnyBits for u16 {}
// SAFETY: as for u8.
unsafe impl AnyBits for u32 {}
// SAFETY: as for u8.
unsafe impl AnyBits for u64 {}
// SAFETY: as for u8.
unsafe impl AnyBits for f64 {}

/// The blocks kept for the next programmes of the process.
static KEPT: Pool = Pool::new(RETAINED_BYTES);

/// Kept blocks whose sizes add up to at most `limit` bytes.
pub(crate) struct Pool {
    blocks: Mutex<Vec<Block>>,
    limit: usize,
}

impl Pool {
    /// An empty pool that keeps up to `limit` bytes.
    const fn new(limit: usize) -> Pool {
        Pool {
            blocks: Mutex::new(Vec::new()),
            limit,
        }
    }

    /// The smallest kept block of at least `bytes` bytes, taken out of the pool, unless it is more than
    /// [`LARGEST_FIT`] times larger (a small buffer must not take the block a full matrix will need); never
    /// for fewer than [`SMALLEST_KEPT`] bytes.
    fn take(&self, bytes: usize) -> Option<Block> {
        if bytes < SMALLEST_KEPT {
            return None;
        }
        let mut kept = self.blocks.lock().unwrap_or_else(PoisonError::into_inner);
        let best = (0..kept.len())
            .filter(|&k| kept[k].bytes >= bytes && kept[k].bytes / LARGEST_FIT <= bytes)
            .min_by_key(|&k| kept[k].bytes)?;
        Some(kept.swap_remove(best))
    }

    /// Keeps `block`, releasing the smallest kept blocks while they exceed the limit in all or number more
    /// than [`MOST_BLOCKS`] (a block larger than the limit, or smaller than [`SMALLEST_KEPT`], is released at
    /// once).
    fn keep(&self, block: Block) {
        if block.bytes > self.limit || block.bytes < SMALLEST_KEPT {
            return;
        }
        let mut kept = self.blocks.lock().unwrap_or_else(PoisonError::into_inner);
        kept.push(block);
        while kept.len() > MOST_BLOCKS || kept.iter().map(|b| b.bytes).sum::<usize>() > self.limit {
            let smallest = (0..kept.len())
                .min_by_key(|&k| kept[k].bytes)
                .expect("the kept blocks exceed a limit, so there is one");
            kept.swap_remove(smallest);
        }
    }
}

/// One allocation of `bytes` bytes, aligned to [`ALIGN`].
struct Block {
    ptr: NonNull<u8>,
    bytes: usize,
}

impl Block {
    /// A new block of at least one byte, zeroed lazily by the system (large blocks are mapped on first
    /// touch, so the strips that write them fault them in); `None` if the allocator refuses.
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
// SAFETY: a `Block` has no interior mutability: its contents are written only through `&mut` (a
// `KeptBuffer`'s `DerefMut`), so shared references on several threads only read them.
unsafe impl Sync for Block {}

/// `len` values in a kept block ([`KEPT`]) or a fresh one. They hold arbitrary values (zero in a fresh
/// block, a previous programme's in a kept one) until written. Dereferences to `[C]`; dropping it keeps the
/// block for the next programmes.
pub(crate) struct KeptBuffer<C: AnyBits> {
    block: Option<Block>,
    pool: &'static Pool,
    len: usize,
    codes: PhantomData<C>,
}

impl<C: AnyBits> KeptBuffer<C> {
    /// Room for `len` values of `what` (named by an `Err(OutOfMemory)` if the allocator refuses it).
    pub(crate) fn new(len: usize, what: &str) -> Result<KeptBuffer<C>> {
        Self::from_pool(len, what, &KEPT)
    }

    /// [`KeptBuffer::new`] from a given pool.
    fn from_pool(len: usize, what: &str, pool: &'static Pool) -> Result<KeptBuffer<C>> {
        let bytes = len.checked_mul(std::mem::size_of::<C>());
        let refused = || StylewarpError::OutOfMemory {
            what: what.to_string(),
            needed: bytes.unwrap_or(usize::MAX),
        };
        let bytes = bytes.ok_or_else(refused)?;
        let block = match pool.take(bytes) {
            Some(block) => block,
            None => Block::allocate(bytes).ok_or_else(refused)?,
        };
        Ok(KeptBuffer {
            block: Some(block),
            pool,
            len,
            codes: PhantomData,
        })
    }
}

impl<C: AnyBits> std::ops::Deref for KeptBuffer<C> {
    type Target = [C];
    fn deref(&self) -> &[C] {
        let block = self
            .block
            .as_ref()
            .expect("a code buffer owns its block until dropped");
        // SAFETY: the block holds at least `len · size_of::<C>()` bytes, aligned for `C` (ALIGN is a multiple
        // of its alignment), and every bit pattern is a valid `C` (`AnyBits`' contract), so all `len` values
        // are initialised whatever the block held before.
        unsafe { std::slice::from_raw_parts(block.ptr.as_ptr().cast::<C>(), self.len) }
    }
}

impl<C: AnyBits> std::ops::DerefMut for KeptBuffer<C> {
    fn deref_mut(&mut self) -> &mut [C] {
        let block = self
            .block
            .as_mut()
            .expect("a code buffer owns its block until dropped");
        // SAFETY: as in `deref`; `&mut self` makes the access exclusive.
        unsafe { std::slice::from_raw_parts_mut(block.ptr.as_ptr().cast::<C>(), self.len) }
    }
}

impl<C: AnyBits> Drop for KeptBuffer<C> {
    fn drop(&mut self) {
        if let Some(block) = self.block.take() {
            self.pool.keep(block);
        }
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

    /// Where a buffer's codes start.
    fn address<C: AnyBits>(buffer: &KeptBuffer<C>) -> usize {
        buffer.as_ptr() as usize
    }

    /// The starts of the blocks `pool` keeps.
    fn kept(pool: &Pool) -> Vec<usize> {
        let blocks = pool.blocks.lock().unwrap_or_else(PoisonError::into_inner);
        blocks.iter().map(|b| b.ptr.as_ptr() as usize).collect()
    }

    #[test]
    fn a_block_is_kept_and_reused_by_a_programme_that_fits_on_any_thread() {
        static POOL: Pool = Pool::new(1 << 20);
        let first = KeptBuffer::<u8>::from_pool(100_000, "codes", &POOL).unwrap();
        assert!(first.iter().all(|&c| c == 0), "a fresh block is zeroed");
        let at = address(&first);
        drop(first);
        assert_eq!(kept(&POOL), vec![at]);
        let mut second = KeptBuffer::<u16>::from_pool(50_000, "codes", &POOL).unwrap();
        assert_eq!((address(&second), second.len()), (at, 50_000));
        second[49_999] = 7;
        assert!(kept(&POOL).is_empty(), "taken out while in use");
        // A programme that does not fit the kept block gets a new one; both are kept afterwards.
        let third = KeptBuffer::<u8>::from_pool(200_000, "codes", &POOL).unwrap();
        let third_at = address(&third);
        drop((second, third));
        let mut blocks = kept(&POOL);
        blocks.sort_unstable();
        let mut expected = vec![at, third_at];
        expected.sort_unstable();
        assert_eq!(blocks, expected);
        // Another thread takes the smallest kept block that fits (a Python call runs on a thread of its own).
        let taken = std::thread::spawn(|| {
            address(&KeptBuffer::<u8>::from_pool(90_000, "codes", &POOL).unwrap())
        });
        assert_eq!(taken.join().unwrap(), at);
    }

    #[test]
    fn the_kept_blocks_stay_below_the_limit() {
        static POOL: Pool = Pool::new(1 << 20);
        drop(KeptBuffer::<u8>::from_pool((1 << 20) + 1, "codes", &POOL).unwrap());
        assert!(
            kept(&POOL).is_empty(),
            "a block above the limit is released"
        );
        let buffers: Vec<_> = [300_000, 400_000, 500_000]
            .iter()
            .map(|&len| KeptBuffer::<u8>::from_pool(len, "codes", &POOL).unwrap())
            .collect();
        let largest = [address(&buffers[1]), address(&buffers[2])];
        drop(buffers);
        // 1.2 MB kept would exceed 1 MiB: the smallest goes.
        let mut blocks = kept(&POOL);
        blocks.sort_unstable();
        let mut expected = largest.to_vec();
        expected.sort_unstable();
        assert_eq!(blocks, expected);
    }

    #[test]
    fn a_small_buffer_leaves_a_much_larger_block_alone() {
        static POOL: Pool = Pool::new(1 << 24);
        let large = KeptBuffer::<u8>::from_pool(1 << 20, "codes", &POOL).unwrap();
        let large_at = address(&large);
        drop(large);
        // A quarter of the block may take it; an eighth gets a block of its own.
        let small = KeptBuffer::<f64>::from_pool((1 << 20) / 64, "a copy of x", &POOL).unwrap();
        assert_ne!(address(&small), large_at);
        assert_eq!(kept(&POOL), vec![large_at]);
        drop(small);
        let quarter = KeptBuffer::<f64>::from_pool((1 << 20) / 32, "a copy of y", &POOL).unwrap();
        assert_eq!(
            address(&quarter),
            large_at,
            "a series copy reuses a code block"
        );
    }

    #[test]
    fn small_blocks_are_not_kept_and_the_count_is_bounded() {
        static POOL: Pool = Pool::new(1 << 30);
        drop(KeptBuffer::<u8>::from_pool(SMALLEST_KEPT - 1, "codes", &POOL).unwrap());
        assert!(
            kept(&POOL).is_empty(),
            "a block under SMALLEST_KEPT is released"
        );
        let buffers: Vec<_> = (0..MOST_BLOCKS + 3)
            .map(|k| KeptBuffer::<u8>::from_pool(SMALLEST_KEPT + 4096 * k, "codes", &POOL).unwrap())
            .collect();
        let mut largest: Vec<usize> = buffers[3..].iter().map(address).collect();
        drop(buffers);
        let mut blocks = kept(&POOL);
        blocks.sort_unstable();
        largest.sort_unstable();
        assert_eq!(blocks, largest, "the three smallest go");
    }

    #[test]
    fn an_impossible_size_is_out_of_memory() {
        for result in [
            KeptBuffer::<u64>::new(usize::MAX / 4, "the traceback codes").map(|b| b.len()),
            KeptBuffer::<u8>::new(isize::MAX as usize, "the traceback codes").map(|b| b.len()),
        ] {
            match result {
                Err(StylewarpError::OutOfMemory { what, .. }) => {
                    assert_eq!(what, "the traceback codes")
                }
                other => panic!("an impossible buffer gave {other:?}"),
            }
        }
    }
}
