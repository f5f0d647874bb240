//! Parsing of whitespace-separated numeric tables, such as the MOTION block of a BVH file: one row per
//! non-blank line, an exact row and column count, and errors that name the line and the problem. Rows are
//! parsed in parallel; nothing is ever silently truncated or padded.

use ndarray::{Array2, Axis};
use rayon::prelude::*;

use crate::control::try_vec;
use crate::{Result, StylewarpError};

/// The most columns (channels) a table may have: 65 536 (e.g. 10 000 joints of six channels fit).
pub const MAX_TABLE_COLUMNS: usize = 1 << 16;

/// The most values (rows × columns) a table may hold: 2^27, i.e. 1 GiB of f64 (e.g. 100 000 frames of
/// 1 342 channels).
pub const MAX_TABLE_VALUES: usize = 1 << 27;

/// Parses `text` into an `(n_rows, n_cols)` array: each non-blank line is one row of exactly `n_cols`
/// finite numbers separated by any ASCII whitespace (spaces, tabs, `\r`). Line numbers in errors count
/// from `first_line` (the 1-based number of the first line of `text` in its file). The same as
/// [`parse_number_table_bytes`] of the text's bytes.
///
/// # Errors
/// [`StylewarpError::MalformedFile`] naming the line: a row with too few or too many values, a value that
/// is not a number or is not finite, or more or fewer rows than `n_rows`; also more than
/// [`MAX_TABLE_COLUMNS`] columns or [`MAX_TABLE_VALUES`] values (refused before anything is allocated, as
/// is a table whose lines are too short to hold `n_cols` values: a value and its separator take at least
/// two bytes), and [`StylewarpError::OutOfMemory`] when the system refuses the table's memory.
///
/// ```
/// let t = stylewarp::table::parse_number_table("1 2\t3\r\n\n4 5 6\n", 10, 2, 3).unwrap();
/// assert_eq!(t[[1, 2]], 6.0);
/// let err = stylewarp::table::parse_number_table("1 2 3\n4 x 6\n", 10, 2, 3).unwrap_err();
/// assert!(err.to_string().contains("line 11"));
/// ```
pub fn parse_number_table(
    text: &str,
    first_line: usize,
    n_rows: usize,
    n_cols: usize,
) -> Result<Array2<f64>> {
    parse_number_table_bytes(text.as_bytes(), first_line, n_rows, n_cols)
}

/// [`parse_number_table`] of raw bytes (e.g. the MOTION block of a file read as bytes, whatever its
/// encoding: numbers and separators are ASCII, and a token that is not is reported as not a number, shown
/// with invalid UTF-8 replaced). Each number is read as Rust's `str::parse::<f64>` reads it (the same
/// correctly rounded values and the same grammar: an optional sign, digits with an optional point and
/// exponent, `inf`/`infinity`/`nan` in any case, the last refused as not finite): the short plain decimals of
/// mocap files exactly on a fast path, any other token with `fast-float2`.
///
/// # Errors
/// As [`parse_number_table`].
pub fn parse_number_table_bytes(
    text: &[u8],
    first_line: usize,
    n_rows: usize,
    n_cols: usize,
) -> Result<Array2<f64>> {
    let lines = data_lines(text, first_line, n_rows, n_cols)?;
    let values = try_vec(n_rows * n_cols, 0.0, "the motion table")?;
    let mut table = Array2::from_shape_vec((n_rows, n_cols), values)
        .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?;
    let outcomes: Vec<Result<()>> = table
        .axis_iter_mut(Axis(0))
        .into_par_iter()
        .zip(lines.par_iter())
        .map(|(mut row, &(line, content))| {
            let row = row
                .as_slice_mut()
                .expect("rows of a standard-layout array are contiguous");
            parse_line(line, content, row)
        })
        .collect();
    outcomes.into_iter().collect::<Result<Vec<()>>>()?;
    Ok(table)
}

/// The non-blank lines of `text` with their 1-based line numbers (the first is `first_line`), checked to be
/// `n_rows` lines that may hold `n_cols` values each, within the limits: everything
/// [`parse_number_table_bytes`] checks before it allocates the table. Parse each with [`parse_line`].
///
/// # Errors
/// [`StylewarpError::MalformedFile`] as [`parse_number_table`] for the row count, the limits and lines too
/// short for `n_cols` values.
pub(crate) fn data_lines(
    text: &[u8],
    first_line: usize,
    n_rows: usize,
    n_cols: usize,
) -> Result<Vec<(usize, &[u8])>> {
    let mut lines: Vec<(usize, &[u8])> = Vec::new();
    let mut begin = 0;
    let mut number = first_line;
    for end in memchr::memchr_iter(b'\n', text).chain([text.len()]) {
        let line = &text[begin..end];
        if line.iter().any(|b| !b.is_ascii_whitespace()) {
            lines.push((number, line));
        }
        begin = end + 1;
        number = number.saturating_add(1);
    }
    if lines.len() != n_rows {
        let last_line = number.saturating_sub(1);
        let problem = if lines.len() < n_rows {
            format!("the header announces {n_rows} frames but only {} data lines follow (truncated file?)", lines.len())
        } else {
            format!(
                "the header announces {n_rows} frames but {} data lines follow",
                lines.len()
            )
        };
        let line = if lines.len() > n_rows {
            lines[n_rows].0
        } else {
            last_line
        };
        return Err(StylewarpError::MalformedFile { line, problem });
    }
    if n_cols > MAX_TABLE_COLUMNS || n_rows.saturating_mul(n_cols) > MAX_TABLE_VALUES {
        return Err(StylewarpError::MalformedFile {
            line: first_line,
            problem: format!(
                "the header announces {n_rows} frames of {n_cols} channels, more than the supported \
                 {MAX_TABLE_COLUMNS} channels or {MAX_TABLE_VALUES} values in all"
            ),
        });
    }
    // A line shorter than 2·n_cols − 1 bytes cannot hold n_cols values: report it before allocating.
    if let Some(&(line, content)) = lines
        .iter()
        .find(|(_, content)| content.len() < (2 * n_cols).saturating_sub(1))
    {
        return Err(StylewarpError::MalformedFile {
            line,
            problem: format!(
                "{} values where the channels need {n_cols}",
                count_tokens(content)
            ),
        });
    }
    Ok(lines)
}

/// Parses data line number `line` (`content`, without its line break) into `row`: exactly `row.len()`
/// finite numbers, or [`StylewarpError::MalformedFile`] naming the line and the problem.
pub(crate) fn parse_line(line: usize, content: &[u8], row: &mut [f64]) -> Result<()> {
    parse_row(content, row).map_err(|problem| StylewarpError::MalformedFile { line, problem })
}

/// The number of whitespace-separated tokens of a line.
fn count_tokens(content: &[u8]) -> usize {
    content
        .split(u8::is_ascii_whitespace)
        .filter(|token| !token.is_empty())
        .count()
}

/// Parses one line into `row` (exactly `row.len()` finite numbers), or says what is wrong with it.
fn parse_row(content: &[u8], row: &mut [f64]) -> std::result::Result<(), String> {
    let n_cols = row.len();
    let mut count = 0;
    let mut at = 0;
    let mut misses = 0;
    loop {
        while at < content.len() && content[at].is_ascii_whitespace() {
            at += 1;
        }
        if at == content.len() {
            break;
        }
        let rest = &content[at..];
        // The plain decimals of mocap files take the fast path (while it keeps accepting this line's tokens);
        // anything else goes to fast-float2, which reads a number exactly as Rust's own parser does (same
        // grammar, correctly rounded).
        let plain = (misses < MAX_PLAIN_MISSES)
            .then(|| plain_decimal(rest))
            .flatten();
        misses += usize::from(plain.is_none());
        let parsed = plain.or_else(|| {
            fast_float2::parse_partial::<f64, _>(rest)
                .ok()
                .filter(|&(_, used)| used == rest.len() || rest[used].is_ascii_whitespace())
        });
        let Some((value, used)) = parsed else {
            let end = rest
                .iter()
                .position(u8::is_ascii_whitespace)
                .unwrap_or(rest.len());
            let token = String::from_utf8_lossy(&rest[..end]);
            return Err(format!("value {} ({token:?}) is not a number", count + 1));
        };
        if !value.is_finite() {
            let token = String::from_utf8_lossy(&rest[..used]);
            return Err(format!("value {} ({token:?}) is not finite", count + 1));
        }
        if count < n_cols {
            row[count] = value;
        }
        count += 1;
        at += used;
    }
    if count != n_cols {
        return Err(format!("{count} values where the channels need {n_cols}"));
    }
    Ok(())
}

/// After this many tokens of a line that [`plain_decimal`] refused (e.g. the 17-digit numbers that
/// `write_bvh` writes), the rest of the line goes straight to the general parser: a refused token costs a
/// scan of its digits on top of the general parse.
const MAX_PLAIN_MISSES: usize = 4;

/// The token at the start of `text` if it is a plain decimal — an optional `-`, at most 19 digits with at
/// most one `.` among or around them, optionally an exponent (`e` or `E`, an optional sign and 1 to 4
/// digits), then whitespace or the end — whose digits form an integer `m ≤ 2⁵³` and whose value is
/// `m · 10^p` with `|p| ≤ 22`: its value and its length in bytes. Otherwise `None`, and the caller uses the
/// general parser (which also words the errors).
///
/// Both `m` and `10^|p|` are exact in an `f64`, so the one correctly rounded IEEE division or
/// multiplication gives the correctly rounded decimal: the same bits as `str::parse::<f64>` (Clinger's fast
/// path; `-0` and `-0.000` give `-0.0` as there). One byte at a time: mocap lines repeat their tokens'
/// lengths from frame to frame, which the branch predictor learns (the documentation's performance page
/// lists the variants measured).
#[inline(always)]
fn plain_decimal(text: &[u8]) -> Option<(f64, usize)> {
    let negative = text.first() == Some(&b'-');
    let mut at = usize::from(negative);
    let mut mantissa = 0u64;
    let mut digits_from = |at: &mut usize| {
        let from = *at;
        while let Some(digit) = digit_at(text, *at) {
            mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(digit));
            *at += 1;
        }
        *at - from
    };
    let mut digits = digits_from(&mut at);
    let mut after_point = 0;
    if text.get(at) == Some(&b'.') {
        at += 1;
        after_point = digits_from(&mut at);
        digits += after_point;
    }
    // At most 19 digits cannot have wrapped the u64.
    if !(1..=19).contains(&digits) || mantissa > 1 << 53 {
        return None;
    }
    let mut power = -(after_point as i64);
    match text.get(at) {
        None => {}
        Some(byte) if byte.is_ascii_whitespace() => {}
        Some(b'e' | b'E') => {
            let (exponent, end) = decimal_exponent(text, at + 1)?;
            power += exponent;
            at = end;
        }
        Some(_) => return None,
    }
    let scale = *EXACT_POWERS_OF_TEN.get(power.unsigned_abs() as usize)?;
    // m ≤ 2⁵³ converts exactly, and as a signed integer in one instruction.
    let m = (mantissa as i64) as f64;
    let magnitude = if power < 0 { m / scale } else { m * scale };
    Some((if negative { -magnitude } else { magnitude }, at))
}

/// The exponent of [`plain_decimal`]'s token, whose `e` ends just before `at`: an optional sign and 1 to 4
/// digits, then whitespace or the end; its value and where it ends. Out of line: most mocap numbers have none.
#[inline(never)]
fn decimal_exponent(text: &[u8], mut at: usize) -> Option<(i64, usize)> {
    let negative = text.get(at) == Some(&b'-');
    at += usize::from(matches!(text.get(at), Some(b'-' | b'+')));
    let from = at;
    let mut exponent = 0i64;
    while let Some(digit) = digit_at(text, at) {
        exponent = exponent * 10 + i64::from(digit);
        at += 1;
        if at - from > 4 {
            return None;
        }
    }
    if at == from || !text.get(at).is_none_or(u8::is_ascii_whitespace) {
        return None;
    }
    Some((if negative { -exponent } else { exponent }, at))
}

/// The value of `text[at]` if it is an ASCII digit.
#[inline(always)]
fn digit_at(text: &[u8], at: usize) -> Option<u8> {
    text.get(at)
        .map(|b| b.wrapping_sub(b'0'))
        .filter(|&d| d < 10)
}

/// The powers of ten that are exact in an `f64`: 10⁰ … 10²².
const EXACT_POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

#[cfg(test)]
mod tests {
    use super::*;

    fn line_of(err: StylewarpError) -> usize {
        match err {
            StylewarpError::MalformedFile { line, .. } => line,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn parses_mixed_whitespace() {
        let t = parse_number_table("  1.5\t-2e3  +3\r\n\r\n.5 5. -0\n\n", 1, 2, 3).unwrap();
        assert_eq!(t, ndarray::array![[1.5, -2000.0, 3.0], [0.5, 5.0, -0.0]]);
    }

    #[test]
    fn reports_the_first_bad_line() {
        let text = "1 2\n3 4 5\n6 x\n";
        assert_eq!(line_of(parse_number_table(text, 7, 3, 2).unwrap_err()), 8);
        assert_eq!(
            line_of(parse_number_table("1 2\n3 nan\n", 7, 2, 2).unwrap_err()),
            8
        );
        assert_eq!(
            line_of(parse_number_table("1 2\n3\n", 1, 2, 2).unwrap_err()),
            2
        );
    }

    /// What Rust's own `str::parse::<f64>` makes of a token in a table: its value, or the error's kind.
    fn std_outcome(token: &str) -> std::result::Result<u64, &'static str> {
        match token.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v.to_bits()),
            Ok(_) => Err("is not finite"),
            Err(_) => Err("is not a number"),
        }
    }

    fn table_outcome(token: &str) -> std::result::Result<u64, &'static str> {
        match parse_number_table(&format!("1 {token} 2"), 1, 1, 3) {
            Ok(t) => Ok(t[[0, 1]].to_bits()),
            Err(e) if e.to_string().contains("is not finite") => Err("is not finite"),
            Err(e) if e.to_string().contains("is not a number") => Err("is not a number"),
            Err(e) => panic!("{token:?}: {e}"),
        }
    }

    #[test]
    fn tokens_parse_exactly_as_std_does() {
        let tricky = [
            "0",
            "-0",
            "+0",
            "1.",
            ".5",
            "+.5",
            "-.5",
            ".",
            "+",
            "-",
            "+-1",
            "e5",
            "1e",
            "1e+",
            "1e-",
            "1E5",
            "1e+05",
            "1e-400",
            "1e400",
            "-1e400",
            "2.2250738585072011e-308",
            "4.9e-324",
            "1.7976931348623157e308",
            "1.7976931348623159e308",
            "0.1",
            "0.30000000000000004",
            "123456789012345678901234567890",
            "0x10",
            "1_0",
            "1,5",
            "١",
            "inf",
            "-inf",
            "+INF",
            "infinity",
            "Infinity",
            "infinit",
            "infx",
            "nan",
            "NaN",
            "-nan",
            "nan(1)",
            "1..2",
            "1.2.3",
            "--1",
            "1e5.5",
            "00012",
            "0.000000000000000000000000000001e30",
            "\u{a0}1",
            "1\u{a0}",
            "9007199254740993",
            "2.47032822920623272e-324",
            // The fast path's edges: 2⁵³ and one above, 19 and 20 digits, powers of ten at ±22 and ±23,
            // exponents of 4 and 5 digits, signs and points in odd places.
            "9007199254740992",
            "-900719925474099.2",
            "90071992547409.93",
            "1234567890123456789",
            "12345678901234567890",
            "0000000000000000001",
            "00000000000000000001",
            "1e22",
            "1e23",
            "-1.5e-22",
            "15e-23",
            "0.1e-21",
            "1e0000",
            "1e00001",
            "1e+0",
            "1E-0",
            "-0e5",
            "-0.000",
            "5.e3",
            ".5e1",
            "1e5e5",
            "1e-",
            "1e+-2",
            "1.5x",
            "-x",
        ];
        for token in tricky {
            assert_eq!(table_outcome(token), std_outcome(token), "{token:?}");
        }
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..20_000 {
            let seed = xorshift(&mut seed);
            let token = match seed % 5 {
                3 => format!(
                    "{}.{:0w$}",
                    (seed >> 30) as i64 % 2000 - 1000,
                    (seed >> 8) % 1_000_000,
                    w = (seed % 9) as usize
                ),
                4 => format!("-{}", (seed >> 11) % 100_000_000_000_000_000),
                0 => format!("{}", f64::from_bits(seed >> 2)),
                1 => format!(
                    "{:e}",
                    (seed % 1_000_003) as f64 * 10f64.powi((seed >> 40) as i32 % 60 - 30)
                ),
                _ => format!(
                    "{}.{}e{}",
                    seed % 1000,
                    (seed >> 20) % 100_000,
                    (seed >> 50) as i64 % 700 - 350
                ),
            };
            assert_eq!(table_outcome(&token), std_outcome(&token), "{token:?}");
        }
    }

    /// Seeded xorshift numbers.
    fn xorshift(seed: &mut u64) -> u64 {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 7;
        *seed ^= *seed << 17;
        *seed
    }

    #[test]
    fn plain_decimals_and_their_neighbours_parse_exactly_as_std_does() {
        // Tokens shaped like the fast path's: 1 to 21 digits, a point anywhere or none, an exponent of up to
        // 6 digits or none, a sign; lines of 6 of them, some lines mostly of tokens the fast path refuses,
        // so that it is switched off within a line too.
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..20_000 {
            let long_digits = xorshift(&mut seed).is_multiple_of(3);
            let tokens: Vec<String> = (0..6)
                .map(|_| {
                    let r = xorshift(&mut seed);
                    let n_digits = if long_digits { 16 + r % 6 } else { 1 + r % 12 } as usize;
                    let mut token: String = (0..n_digits)
                        .map(|_| char::from(b'0' + (xorshift(&mut seed) % 10) as u8))
                        .collect();
                    if r >> 8 & 3 != 0 {
                        token.insert((r >> 10) as usize % (n_digits + 1), '.');
                    }
                    if r >> 20 & 3 == 0 {
                        let sign = ["", "-", "+"][(r >> 22) as usize % 3];
                        // 1 to 6 exponent digits (leading zeros), below 30: the values stay finite.
                        let (exponent, width) = ((r >> 24) % 30, 1 + (r >> 40) as usize % 6);
                        let e = ["e", "E"][(r >> 44) as usize % 2];
                        token.push_str(&format!("{e}{sign}{exponent:0width$}"));
                    }
                    if r >> 50 & 1 == 1 {
                        token.insert(0, '-');
                    }
                    token
                })
                .collect();
            let line = tokens.join(" ");
            let table = parse_number_table(&line, 1, 1, 6).unwrap();
            for (token, value) in tokens.iter().zip(table.iter()) {
                let expected: f64 = token.parse().unwrap();
                assert_eq!(value.to_bits(), expected.to_bits(), "{token:?} in {line:?}");
            }
        }
    }

    #[test]
    fn bytes_that_are_not_utf8_are_named_not_a_number() {
        let err = parse_number_table_bytes(b"1 2\n3 \xe94\n", 4, 2, 2).unwrap_err();
        assert_eq!(line_of(err.clone()), 5);
        assert!(
            err.to_string()
                .contains("value 2 (\"\u{fffd}4\") is not a number"),
            "{err}"
        );
    }

    #[test]
    fn row_count_must_match() {
        assert!(parse_number_table("1 2\n3 4\n", 1, 3, 2)
            .unwrap_err()
            .to_string()
            .contains("only 2 data lines"));
        assert_eq!(
            line_of(parse_number_table("1 2\n3 4\n5 6\n", 1, 2, 2).unwrap_err()),
            3
        );
        assert_eq!(parse_number_table("", 1, 0, 2).unwrap().dim(), (0, 2));
    }

    #[test]
    fn huge_announced_sizes_are_refused_before_allocating() {
        for n_cols in [usize::MAX, MAX_TABLE_COLUMNS + 1] {
            let err = parse_number_table("1 2\n", 5, 1, n_cols).unwrap_err();
            assert!(err.to_string().contains("more than the supported"), "{err}");
            assert_eq!(line_of(err), 5);
        }
        // 20 000 rows of 10 000 channels: 200 M values, above the value limit.
        let text = "0\n".repeat(20_000);
        let err = parse_number_table(&text, 1, 20_000, 10_000).unwrap_err();
        assert!(err.to_string().contains("values in all"), "{err}");
        // Short lines that cannot hold the announced channels: named without a 1.6 GB allocation.
        let err = parse_number_table(&text, 3, 20_000, 5_000).unwrap_err();
        assert_eq!(line_of(err.clone()), 3);
        assert!(
            err.to_string()
                .contains("1 values where the channels need 5000"),
            "{err}"
        );
    }
}
