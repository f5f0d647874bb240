//! `table::parse_number_table` on arbitrary text and announced sizes: it must return `Ok` with exactly the
//! announced shape and, token by token, the bits of `str::parse::<f64>` (finite, since an accepted token
//! parses), or an `Err` — never panic, abort or allocate beyond its limits.
#![no_main]

use libfuzzer_sys::fuzz_target;
use stylewarp::table::{parse_number_table, MAX_TABLE_VALUES};

fuzz_target!(|data: &[u8]| {
    if data.len() < 3 {
        return;
    }
    // The first three bytes choose the sizes: mostly small, sometimes huge (resource bombs).
    let size = |b: u8| match b >> 6 {
        0 | 1 => usize::from(b & 15),
        2 => usize::from(b & 63) * 1000,
        _ => usize::MAX >> (b & 63),
    };
    let (n_rows, n_cols, first_line) = (size(data[0]), size(data[1]), usize::from(data[2]));
    let text = String::from_utf8_lossy(&data[3..]);
    if let Ok(table) = parse_number_table(&text, first_line, n_rows, n_cols) {
        assert_eq!(table.dim(), (n_rows, n_cols));
        assert!(n_rows * n_cols <= MAX_TABLE_VALUES);
        assert!(table.iter().all(|v| v.is_finite()));
        // Every value is what Rust's own parser makes of its token, to the bit (the fast path included).
        let tokens = text.split(|c: char| c.is_ascii_whitespace()).filter(|t| !t.is_empty());
        for (token, value) in tokens.zip(table.iter()) {
            let expected: f64 = token.parse().expect("an accepted token parses");
            assert_eq!(value.to_bits(), expected.to_bits(), "{token:?}");
        }
    }
});
