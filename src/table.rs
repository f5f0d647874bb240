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
/// from `first_line` (the 1-based number of the first line of `text` in its file).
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
    let lines: Vec<(usize, &str)> = text
        .split('\n')
        .enumerate()
        .filter(|(_, line)| !line.trim_ascii().is_empty())
        .map(|(k, line)| (first_line + k, line))
        .collect();
    if lines.len() != n_rows {
        let last_line = first_line + text.split('\n').count().saturating_sub(1);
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
        let count = content.split_ascii_whitespace().count();
        return Err(StylewarpError::MalformedFile {
            line,
            problem: format!("{count} values where the channels need {n_cols}"),
        });
    }
    let values = try_vec(n_rows * n_cols, 0.0, "the motion table")?;
    let mut table = Array2::from_shape_vec((n_rows, n_cols), values)
        .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?;
    let outcomes: Vec<Result<()>> = table
        .axis_iter_mut(Axis(0))
        .into_par_iter()
        .zip(lines.par_iter())
        .map(|(mut row, &(line, content))| {
            let mut count = 0;
            for token in content.split_ascii_whitespace() {
                let value: f64 = token.parse().map_err(|_| StylewarpError::MalformedFile {
                    line,
                    problem: format!("value {} ({token:?}) is not a number", count + 1),
                })?;
                if !value.is_finite() {
                    return Err(StylewarpError::MalformedFile {
                        line,
                        problem: format!("value {} ({token:?}) is not finite", count + 1),
                    });
                }
                if count < n_cols {
                    row[count] = value;
                }
                count += 1;
            }
            if count != n_cols {
                return Err(StylewarpError::MalformedFile {
                    line,
                    problem: format!("{count} values where the channels need {n_cols}"),
                });
            }
            Ok(())
        })
        .collect();
    outcomes.into_iter().collect::<Result<Vec<()>>>()?;
    Ok(table)
}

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
