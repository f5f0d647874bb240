//! The HIERARCHY section and the MOTION header (`Frames:`, `Frame Time:`) of a BVH file, parsed from its
//! bytes: the one header parser of `stylewarp.read_bvh` and [`crate::motion::Motion::read_bvh`].
//!
//! The header is decoded as UTF-8 when it is valid UTF-8, else as Latin-1 (every byte a character), so
//! joint names in either encoding read back; a UTF-8 byte order mark at the start is skipped. Tokens are
//! split at Unicode whitespace (and the ASCII separators `\x1c`–`\x1f`), lines at `\n` only, so tabs,
//! CRLF and odd whitespace are accepted. Numbers are read as Python's `float` reads them (underscores
//! between digits included). A malformed header is a [`StylewarpError::MalformedFile`] naming the line and
//! the problem: the token found, the joint concerned, the limit exceeded.

use crate::bvh_motion::Channel;
use crate::{Result, StylewarpError};

/// The most frames a BVH file may declare (`Frames:`); larger counts are refused before anything is read.
pub const MAX_FRAMES: u64 = 100_000_000;
/// The most joint-frames (frames × joints) a BVH file may hold: a take keeps 7 `f64` per joint and frame,
/// so this bounds its arrays at about 1.1 GB. Larger files are refused before anything is allocated.
pub const MAX_JOINT_FRAMES: u64 = 20_000_000;
/// The range of `Frame Time:` (seconds) a BVH file may hold: 1 µs (1 MHz) to 10 s (0.1 fps). Beyond it the
/// value is a typo or a unit error.
pub const FRAME_TIME_RANGE: (f64, f64) = (1e-6, 10.0);

/// The UTF-8 byte order mark some editors put at the start of a text file.
const BOM: &[u8] = b"\xef\xbb\xbf";

/// The canonical channel names, sorted (what an error lists as known).
const KNOWN_CHANNELS: [&str; 6] = [
    "Xposition",
    "Xrotation",
    "Yposition",
    "Yrotation",
    "Zposition",
    "Zrotation",
];

/// A BVH header as [`parse_header`] reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhHeader {
    /// Joint names (ROOT and JOINT entries, file order), the words of each joined by single spaces.
    pub names: Vec<String>,
    /// Parent index per joint, −1 for a root.
    pub parents: Vec<i64>,
    /// The OFFSET of each joint.
    pub offsets: Vec<[f64; 3]>,
    /// The channels of each joint, file order.
    pub channels: Vec<Vec<Channel>>,
    /// `(parent joint, OFFSET)` of each End Site, file order.
    pub end_sites: Vec<(usize, [f64; 3])>,
    /// `Frames:`.
    pub n_frames: usize,
    /// `Frame Time:` in seconds (within [`FRAME_TIME_RANGE`]).
    pub frame_time: f64,
    /// Byte offset (in the data given, byte order mark included) of the first MOTION data line (the end of
    /// the data when there is none).
    pub data_start: usize,
    /// Line number (1-based, the byte order mark's line counted as line 1) of the first MOTION data line.
    pub first_data_line: usize,
    /// The line of the `MOTION` keyword.
    pub motion_line: usize,
}

/// A ROOT, JOINT or End Site while the hierarchy is parsed.
struct Node {
    name: String,
    line: usize,
    parent: Option<usize>,
    offset: Option<[f64; 3]>,
    channels: Option<Vec<Channel>>,
    is_end_site: bool,
}

/// The error at `line`.
fn fail(line: usize, problem: impl Into<String>) -> StylewarpError {
    StylewarpError::MalformedFile {
        line,
        problem: problem.into(),
    }
}

/// Whitespace as Python's `str.split()` sees it: Unicode whitespace and the separators `\x1c`–`\x1f`.
fn is_space(c: char) -> bool {
    c.is_whitespace() || matches!(c, '\x1c'..='\x1f')
}

/// The whitespace-separated tokens of one decoded line.
fn tokens(line: &str) -> Vec<&str> {
    line.split(is_space).filter(|t| !t.is_empty()).collect()
}

/// `text` quoted as Python's `repr` of a string shows it (how the messages quote tokens and names).
fn quoted(text: &str) -> String {
    let quote = if text.contains('\'') && !text.contains('"') {
        '"'
    } else {
        '\''
    };
    let mut out = String::with_capacity(text.len() + 2);
    out.push(quote);
    for c in text.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c == quote => {
                out.push('\\');
                out.push(c);
            }
            c if c.is_control() => out.push_str(&format!("\\x{:02x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push(quote);
    out
}

/// A list of tokens as Python shows a list of strings: `['a', 'b']`.
fn quoted_list<S: AsRef<str>>(items: &[S]) -> String {
    let inner: Vec<String> = items.iter().map(|s| quoted(s.as_ref())).collect();
    format!("[{}]", inner.join(", "))
}

/// `value` as Python's `format(value, "g")`: six significant digits, exponent form below 1e-4 and from
/// 1e6 on, trailing zeros dropped.
fn general(value: f64) -> String {
    if !value.is_finite() {
        return format!("{value}");
    }
    if value == 0.0 {
        return if value.is_sign_negative() { "-0" } else { "0" }.into();
    }
    let scientific = format!("{value:.5e}");
    let (mantissa, exponent) = scientific.split_once('e').unwrap_or((&scientific, "0"));
    let exponent: i32 = exponent.parse().unwrap_or(0);
    let trim = |s: &str| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if (-4..6).contains(&exponent) {
        let decimals = usize::try_from(5 - exponent).unwrap_or(0);
        trim(&format!("{value:.decimals$}"))
    } else {
        let sign = if exponent < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", trim(mantissa), exponent.abs())
    }
}

/// `token` without the underscores Python's `float` and `int` allow between two digits, or `None` when an
/// underscore stands anywhere else.
fn without_underscores(token: &str) -> Option<String> {
    if !token.contains('_') {
        return Some(token.to_owned());
    }
    let chars: Vec<char> = token.chars().collect();
    let fine = (0..chars.len()).all(|k| {
        chars[k] != '_'
            || (k > 0
                && k + 1 < chars.len()
                && chars[k - 1].is_ascii_digit()
                && chars[k + 1].is_ascii_digit())
    });
    fine.then(|| token.replace('_', ""))
}

/// Python's `float(token)`: `None` when it is not a number.
fn python_float(token: &str) -> Option<f64> {
    // Rust reads what Python does ("1e5", ".5", "5.", "+1", "inf", "nan") and refuses the same ("0x1", "1e").
    without_underscores(token)?.parse::<f64>().ok()
}

/// Python's `int(token)` as a canonical decimal (sign and digits, no leading zeros), or `None`.
fn python_int(token: &str) -> Option<String> {
    let plain = without_underscores(token)?;
    let (negative, digits) = match plain.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, plain.strip_prefix('+').unwrap_or(&plain)),
    };
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let trimmed = digits.trim_start_matches('0');
    Some(match (trimmed.is_empty(), negative) {
        (true, _) => "0".to_owned(),
        (false, true) => format!("-{trimmed}"),
        (false, false) => trimmed.to_owned(),
    })
}

/// `count` finite numbers from `tokens` (an OFFSET line's, `Frame Time:`'s), the error naming `what`.
fn finite_floats(tokens: &[&str], count: usize, line: usize, what: &str) -> Result<Vec<f64>> {
    if tokens.len() != count {
        return Err(fail(
            line,
            format!("{what} needs {count} numbers; got {}", tokens.len()),
        ));
    }
    let values = tokens
        .iter()
        .map(|t| python_float(t))
        .collect::<Option<Vec<f64>>>()
        .ok_or_else(|| {
            fail(
                line,
                format!(
                    "{what} holds a value that is not a number: {}",
                    tokens.join(" ")
                ),
            )
        })?;
    if !values.iter().all(|v| v.is_finite()) {
        return Err(fail(
            line,
            format!("{what} holds a non-finite value: {}", tokens.join(" ")),
        ));
    }
    Ok(values)
}

/// The lines of `data` from byte `at` on, split at `\n` only, decoded as UTF-8 or Latin-1.
struct Lines<'a> {
    data: &'a [u8],
    at: usize,
    number: usize,
    latin1: bool,
}

/// Why one decoding of the header stopped.
enum Stop {
    /// A header line is not UTF-8: decode the header as Latin-1.
    NotUtf8,
    /// The header is malformed.
    Malformed(StylewarpError),
}

impl From<StylewarpError> for Stop {
    fn from(err: StylewarpError) -> Self {
        Stop::Malformed(err)
    }
}

impl<'a> Lines<'a> {
    /// The next line's number and text; `Ok(None)` at the end of the data.
    fn next_line(&mut self) -> std::result::Result<Option<(usize, String)>, Stop> {
        if self.at >= self.data.len() {
            return Ok(None);
        }
        let rest = &self.data[self.at..];
        let end = memchr::memchr(b'\n', rest).unwrap_or(rest.len());
        self.at += end + 1;
        self.number += 1;
        let bytes = &rest[..end];
        let text = if self.latin1 {
            bytes.iter().map(|&b| char::from(b)).collect()
        } else {
            std::str::from_utf8(bytes)
                .map_err(|_| Stop::NotUtf8)?
                .to_owned()
        };
        Ok(Some((self.number, text)))
    }
}

/// The header of a BVH file's bytes `data`: its skeleton, frame count and time, and where the MOTION data
/// lines start.
///
/// # Errors
/// [`StylewarpError::MalformedFile`] naming the line and the problem for a header the format does not
/// allow: a first word other than HIERARCHY, an unknown keyword, unbalanced braces, a ROOT inside a joint,
/// a JOINT or End Site outside one, a name missing, an OFFSET without three finite numbers, an unknown or
/// repeated channel, a channel count that differs from the names, a joint without OFFSET or CHANNELS, no
/// MOTION section, a missing or bad `Frames:` / `Frame Time:` (above [`MAX_FRAMES`], zero frames, outside
/// [`FRAME_TIME_RANGE`]), more than [`MAX_JOINT_FRAMES`] joint-frames, or joint names that repeat.
///
/// ```
/// let text = b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 1 2\n CHANNELS 1 Zrotation\n End Site\n {\n  OFFSET 0 0 1\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n30\n";
/// let header = stylewarp::bvh_header::parse_header(text).unwrap();
/// assert_eq!((header.names[0].as_str(), header.n_frames, header.first_data_line), ("Hips", 1, 14));
/// assert_eq!(&text[header.data_start..], b"30\n");
/// let err = stylewarp::bvh_header::parse_header(b"HIERARCHY\nROOT Hips\n").unwrap_err();
/// assert_eq!(err.to_string(), "line 2: no MOTION section (truncated file?)");
/// ```
pub fn parse_header(data: &[u8]) -> Result<BvhHeader> {
    match parse_decoded(data, false) {
        Ok(header) => Ok(header),
        Err(Stop::Malformed(err)) => Err(err),
        Err(Stop::NotUtf8) => match parse_decoded(data, true) {
            Ok(header) => Ok(header),
            Err(Stop::Malformed(err)) => Err(err),
            Err(Stop::NotUtf8) => unreachable!("every byte is a Latin-1 character"),
        },
    }
}

/// [`parse_header`] with the header decoded as Latin-1 (`latin1`) or UTF-8.
fn parse_decoded(data: &[u8], latin1: bool) -> std::result::Result<BvhHeader, Stop> {
    let mut lines = Lines {
        data,
        at: if data.starts_with(BOM) { BOM.len() } else { 0 },
        number: 0,
        latin1,
    };
    let mut nodes: Vec<Node> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut pending: Option<usize> = None;
    let mut seen_hierarchy = false;
    let mut motion_line = None;
    while let Some((line, text)) = lines.next_line()? {
        let words = tokens(&text);
        let Some(&keyword) = words.first() else {
            continue;
        };
        if !seen_hierarchy {
            if keyword.to_uppercase() != "HIERARCHY" {
                return Err(fail(
                    line,
                    format!(
                        "a BVH file starts with HIERARCHY; found {}",
                        quoted(keyword)
                    ),
                )
                .into());
            }
            seen_hierarchy = true;
            continue;
        }
        if keyword == "MOTION" {
            motion_line = Some(line);
            break;
        }
        if let Some(p) = pending {
            if keyword != "{" {
                return Err(fail(
                    line,
                    format!(
                        "expected '{{' to open {}; found {}",
                        quoted(&nodes[p].name),
                        quoted(keyword)
                    ),
                )
                .into());
            }
        }
        let top = stack.last().copied();
        match keyword {
            "ROOT" | "JOINT" => {
                if let (Some(t), "ROOT") = (top, keyword) {
                    return Err(fail(
                        line,
                        format!("ROOT inside {}: is a '}}' missing?", quoted(&nodes[t].name)),
                    )
                    .into());
                }
                if keyword == "JOINT" && top.is_none_or(|t| nodes[t].is_end_site) {
                    return Err(fail(line, "JOINT outside a ROOT or JOINT block").into());
                }
                let opens = words.last() == Some(&"{");
                let name_words = if opens {
                    &words[1..words.len() - 1]
                } else {
                    &words[1..]
                };
                if name_words.is_empty() {
                    return Err(fail(line, format!("{keyword} without a name")).into());
                }
                nodes.push(Node {
                    name: name_words.join(" "),
                    line,
                    parent: top,
                    offset: None,
                    channels: None,
                    is_end_site: false,
                });
                if opens {
                    stack.push(nodes.len() - 1);
                } else {
                    pending = Some(nodes.len() - 1);
                }
            }
            "End" => {
                let Some(t) =
                    top.filter(|&t| words.get(1) == Some(&"Site") && !nodes[t].is_end_site)
                else {
                    return Err(fail(
                        line,
                        "'End Site' must follow the name End and sit inside a JOINT block",
                    )
                    .into());
                };
                nodes.push(Node {
                    name: "End Site".into(),
                    line,
                    parent: Some(t),
                    offset: None,
                    channels: None,
                    is_end_site: true,
                });
                if words.last() == Some(&"{") {
                    stack.push(nodes.len() - 1);
                } else {
                    pending = Some(nodes.len() - 1);
                }
            }
            "{" => {
                let Some(p) = pending.take() else {
                    return Err(
                        fail(line, "'{' without a ROOT, JOINT or End Site before it").into(),
                    );
                };
                stack.push(p);
            }
            "}" => {
                if stack.pop().is_none() {
                    return Err(fail(line, "unbalanced braces: '}' closes nothing").into());
                }
            }
            "OFFSET" => {
                let Some(t) = top else {
                    return Err(fail(line, "OFFSET outside a joint").into());
                };
                let v = finite_floats(&words[1..], 3, line, "OFFSET")?;
                nodes[t].offset = Some([v[0], v[1], v[2]]);
            }
            "CHANNELS" => {
                let Some(t) = top.filter(|&t| !nodes[t].is_end_site) else {
                    return Err(fail(line, "CHANNELS outside a ROOT or JOINT block").into());
                };
                let Some(count) = words.get(1).and_then(|w| python_int(w)) else {
                    return Err(fail(line, "CHANNELS needs a channel count").into());
                };
                let names = &words[2..];
                if count != names.len().to_string() {
                    return Err(fail(
                        line,
                        format!(
                            "CHANNELS announces {count} channels but names {}",
                            names.len()
                        ),
                    )
                    .into());
                }
                let unknown: Vec<&str> = names
                    .iter()
                    .copied()
                    .filter(|n| Channel::parse(n).is_none())
                    .collect();
                if !unknown.is_empty() {
                    return Err(fail(
                        line,
                        format!(
                            "unknown channel name(s) {}; known: {}",
                            quoted_list(&unknown),
                            quoted_list(&KNOWN_CHANNELS)
                        ),
                    )
                    .into());
                }
                let channels: Vec<Channel> =
                    names.iter().filter_map(|n| Channel::parse(n)).collect();
                if (1..channels.len()).any(|k| channels[..k].contains(&channels[k])) {
                    return Err(
                        fail(line, format!("repeated channel in {}", quoted_list(names))).into(),
                    );
                }
                nodes[t].channels = Some(channels);
            }
            _ => {
                return Err(fail(
                    line,
                    format!(
                        "unknown keyword {} in the HIERARCHY section",
                        quoted(keyword)
                    ),
                )
                .into())
            }
        }
    }
    let last_line = lines.number;
    if !seen_hierarchy {
        return Err(fail(last_line.max(1), "empty file: no HIERARCHY section").into());
    }
    let Some(motion_line) = motion_line else {
        return Err(fail(last_line, "no MOTION section (truncated file?)").into());
    };
    if let Some(open) = stack.last().copied().or(pending) {
        let node = &nodes[open];
        return Err(fail(
            motion_line,
            format!(
                "unbalanced braces: {} (line {}) is never closed",
                quoted(&node.name),
                node.line
            ),
        )
        .into());
    }
    let joints: Vec<usize> = (0..nodes.len())
        .filter(|&k| !nodes[k].is_end_site)
        .collect();
    if joints.is_empty() {
        return Err(fail(motion_line, "the HIERARCHY section defines no joints").into());
    }
    for node in &nodes {
        if node.offset.is_none() {
            return Err(fail(node.line, format!("{} has no OFFSET", quoted(&node.name))).into());
        }
        if !node.is_end_site && node.channels.is_none() {
            return Err(fail(
                node.line,
                format!("joint {} has no CHANNELS line", quoted(&node.name)),
            )
            .into());
        }
    }
    let (n_frames, frame_time) = motion_header(&mut lines)?;
    if (n_frames as u64).saturating_mul(joints.len() as u64) > MAX_JOINT_FRAMES {
        return Err(fail(
            motion_line,
            format!(
                "{n_frames} frames × {} joints exceed the limit of {MAX_JOINT_FRAMES} joint-frames a BVH file \
                 may hold (about 1.1 GB of rotations and translations); split the take",
                joints.len()
            ),
        )
        .into());
    }
    let mut index_of = vec![usize::MAX; nodes.len()];
    for (j, &k) in joints.iter().enumerate() {
        index_of[k] = j;
    }
    let mut header = BvhHeader {
        names: Vec::with_capacity(joints.len()),
        parents: Vec::with_capacity(joints.len()),
        offsets: Vec::with_capacity(joints.len()),
        channels: Vec::with_capacity(joints.len()),
        end_sites: Vec::new(),
        n_frames,
        frame_time,
        data_start: lines.at.min(data.len()),
        first_data_line: lines.number + 1,
        motion_line,
    };
    for node in nodes {
        // Every OFFSET and every joint's CHANNELS were checked above; an End Site always has a parent.
        let offset = node.offset.unwrap_or_default();
        let parent = node.parent.map(|p| index_of[p]);
        if node.is_end_site {
            header.end_sites.push((parent.unwrap_or_default(), offset));
        } else {
            header.channels.push(node.channels.unwrap_or_default());
            header.names.push(node.name);
            header.parents.push(parent.map_or(-1, |p| p as i64));
            header.offsets.push(offset);
        }
    }
    let mut seen = std::collections::HashSet::with_capacity(header.names.len());
    if !header.names.iter().all(|name| seen.insert(name.as_str())) {
        return Err(fail(
            motion_line,
            format!("joint names must be unique: {}", quoted_list(&header.names)),
        )
        .into());
    }
    Ok(header)
}

/// `Frames:` and `Frame Time:` after MOTION (in either order, blank lines between).
fn motion_header(lines: &mut Lines) -> std::result::Result<(usize, f64), Stop> {
    let mut frames: Option<(Vec<String>, usize)> = None;
    let mut time: Option<(Vec<String>, usize)> = None;
    while frames.is_none() || time.is_none() {
        let Some((line, text)) = lines.next_line()? else {
            let missing = if frames.is_none() {
                "Frames"
            } else {
                "Frame Time"
            };
            return Err(fail(
                lines.number,
                format!("the MOTION section has no '{missing}:' line (truncated file?)"),
            )
            .into());
        };
        let spaced = text.replace(':', ": ");
        let words = tokens(&spaced);
        let Some(first) = words.first() else {
            continue;
        };
        let owned = |from: usize| words[from..].iter().map(|w| (*w).to_owned()).collect();
        if first.to_lowercase() == "frames:" && frames.is_none() {
            frames = Some((owned(1), line));
        } else if words.len() >= 2
            && first.to_lowercase() == "frame"
            && words[1].to_lowercase() == "time:"
        {
            time = Some((owned(2), line));
        } else {
            return Err(fail(
                line,
                format!(
                    "expected 'Frames: N' and 'Frame Time: T' after MOTION; found {}",
                    quoted(first)
                ),
            )
            .into());
        }
    }
    let (Some((count, frames_line)), Some((time_words, time_line))) = (frames, time) else {
        unreachable!("the loop ends once both are found");
    };
    let digits = match count.as_slice() {
        [c] if !c.is_empty() && c.bytes().all(|b| b.is_ascii_digit()) => c.as_str(),
        _ => {
            let shown = count.join(" ");
            let shown = if shown.chars().count() <= 40 {
                shown
            } else {
                format!("{}...", shown.chars().take(37).collect::<String>())
            };
            return Err(fail(
                frames_line,
                format!("'Frames:' needs a whole number; got {}", quoted(&shown)),
            )
            .into());
        }
    };
    let n_frames = digits
        .parse::<u64>()
        .ok()
        .filter(|&n| n <= MAX_FRAMES)
        .ok_or_else(|| {
            fail(
                frames_line,
                format!("'Frames:' is above the limit of {MAX_FRAMES} frames a BVH file may hold"),
            )
        })?;
    if n_frames == 0 {
        return Err(fail(frames_line, "the file holds no frames (Frames: 0)").into());
    }
    let words: Vec<&str> = time_words.iter().map(String::as_str).collect();
    let frame_time = finite_floats(&words, 1, time_line, "'Frame Time:'")?[0];
    let (low, high) = FRAME_TIME_RANGE;
    if !(low..=high).contains(&frame_time) {
        return Err(fail(
            time_line,
            format!(
                "'Frame Time:' must be between {} and {} seconds per frame ({} to {} fps); got {}",
                general(low),
                general(high),
                general(1.0 / high),
                general(1.0 / low),
                general(frame_time)
            ),
        )
        .into());
    }
    let n_frames = usize::try_from(n_frames).map_err(|_| {
        fail(
            frames_line,
            "'Frames:' does not fit this machine's address space",
        )
    })?;
    Ok((n_frames, frame_time))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::euler::Axis;

    const FILE: &str = "HIERARCHY\r\nROOT Hips Centre {\n\tOFFSET 1 2 3\n\tCHANNELS 6 Xposition Yposition \
        Zposition zROTATION Xrotation Yrotation\n\tJOINT Spine\n\t{\n\t\tOFFSET 0 1.5 -0\n\t\tCHANNELS 3 \
        Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 2 0\n\t\t}\n\t}\n}\nMOTION\n\
        Frame Time:\t0.25\nFrames:2\n\n1 2 3 4 5 6 7 8 9\n";

    #[test]
    fn a_header_gives_its_skeleton_and_where_the_numbers_start() {
        let header = parse_header(FILE.as_bytes()).unwrap();
        assert_eq!(header.names, vec!["Hips Centre", "Spine"]);
        assert_eq!(header.parents, vec![-1, 0]);
        assert_eq!(header.offsets, vec![[1.0, 2.0, 3.0], [0.0, 1.5, -0.0]]);
        assert_eq!(header.channels[0][3], Channel::Rotation(Axis::Z));
        assert_eq!(header.channels[1].len(), 3);
        assert_eq!(header.end_sites, vec![(1, [0.0, 2.0, 0.0])]);
        assert_eq!((header.n_frames, header.frame_time), (2, 0.25));
        assert_eq!(
            &FILE.as_bytes()[header.data_start..],
            b"\n1 2 3 4 5 6 7 8 9\n"
        );
        assert_eq!(header.first_data_line, 18);
    }

    #[test]
    fn a_malformed_header_names_the_line_and_the_problem() {
        let with = |from: &str, to: &str| FILE.replacen(from, to, 1);
        for (bad, expected) in [
            (with("HIERARCHY", "HIERARCH"), "line 1: a BVH file starts with HIERARCHY; found 'HIERARCH'"),
            (with("OFFSET 1 2 3", "OFFSET 1 2"), "line 3: OFFSET needs 3 numbers; got 2"),
            (with("OFFSET 1 2 3", "OFFSET 1 2 nan"), "line 3: OFFSET holds a non-finite value: 1 2 nan"),
            (with("OFFSET 1 2 3", "OFFSET 1 2 1__0"), "line 3: OFFSET holds a value that is not a number"),
            (with("CHANNELS 3", "CHANNELS 2"), "line 8: CHANNELS announces 2 channels but names 3"),
            (with("CHANNELS 3", "CHANNELS x"), "line 8: CHANNELS needs a channel count"),
            (
                with("Zrotation Xrotation Yrotation", "Zrotation Zrotation Yrotation"),
                "line 8: repeated channel in ['Zrotation', 'Zrotation', 'Yrotation']",
            ),
            (
                with("Zrotation Xrotation Yrotation", "Zrotation Wrotation Yrotation"),
                "line 8: unknown channel name(s) ['Wrotation']; known: ['Xposition', 'Xrotation',",
            ),
            (with("JOINT Spine", "ROOT Spine"), "line 5: ROOT inside 'Hips Centre': is a '}' missing?"),
            (with("JOINT Spine", "JOINT"), "line 5: JOINT without a name"),
            (with("\t\t}\n\t}\n}", "\t\t}\n\t}\n"), "line 15: unbalanced braces: 'Hips Centre' (line 2)"),
            (with("\t\t}\n\t}\n}", "\t\t}\n\t}\n}\n}"), "line 15: unbalanced braces: '}' closes nothing"),
            (with("\t\t\tOFFSET 0 2 0\n", ""), "line 9: 'End Site' has no OFFSET"),
            (with("Frames:2", "Frames: 0"), "line 17: the file holds no frames (Frames: 0)"),
            (with("Frames:2", "Frames: 2 3"), "line 17: 'Frames:' needs a whole number; got '2 3'"),
            (with("Frames:2", "Frames: +2"), "line 17: 'Frames:' needs a whole number; got '+2'"),
            (with("Frames:2", "Frames: 100000001"), "line 17: 'Frames:' is above the limit of 100000000"),
            (
                with("Frame Time:\t0.25", "Frame Time: 20"),
                "line 16: 'Frame Time:' must be between 1e-06 and 10 seconds per frame (0.1 to 1e+06 fps); got 20",
            ),
            (with("Frame Time:\t0.25", "Frame Time: 0.25 0.5"), "line 16: 'Frame Time:' needs 1 numbers; got 2"),
            (with("Frame Time:\t0.25\n", ""), "line 18: expected 'Frames: N' and 'Frame Time: T' after MOTION; found '1'"),
            (with("Frame Time:\t0.25\nFrames:2\n\n1 2 3 4 5 6 7 8 9\n", "Frames: 2\n"), "line 16: the MOTION section has no 'Frame Time:' line"),
            (with("MOTION", "MOTIONS"), "line 15: unknown keyword 'MOTIONS' in the HIERARCHY section"),
            (with("MOTION", "OFFSET 0 0 0\nMOTION"), "line 15: OFFSET outside a joint"),
            (with("JOINT Spine", "JOINT Hips Centre"), "line 15: joint names must be unique: ['Hips Centre', 'Hips Centre']"),
            (with("JOINT Spine", "JOINT Spine\nBanana"), "line 6: expected '{' to open 'Spine'; found 'Banana'"),
            (String::new(), "line 1: empty file: no HIERARCHY section"),
        ] {
            let err = parse_header(bad.as_bytes()).unwrap_err();
            assert!(matches!(err, StylewarpError::MalformedFile { .. }), "{bad:?}");
            assert!(err.to_string().starts_with(expected), "{bad:?}: {err}");
        }
    }

    #[test]
    fn pythons_number_syntax_latin1_names_and_a_byte_order_mark_are_read() {
        let with = |from: &str, to: &str| FILE.replacen(from, to, 1);
        let underscores =
            with("OFFSET 1 2 3", "OFFSET 1_0 2 3").replacen("CHANNELS 3", "CHANNELS 0_3", 1);
        let header = parse_header(underscores.as_bytes()).unwrap();
        assert_eq!(header.offsets[0], [10.0, 2.0, 3.0]);
        let utf8 = with("JOINT Spine", "JOINT Spïne\u{a0}x");
        assert_eq!(parse_header(utf8.as_bytes()).unwrap().names[1], "Spïne x");
        let latin1: Vec<u8> = utf8.chars().map(|c| c as u32 as u8).collect();
        assert_eq!(parse_header(&latin1).unwrap().names[1], "Spïne x");
        let mut bom = BOM.to_vec();
        bom.extend_from_slice(FILE.as_bytes());
        let header = parse_header(&bom).unwrap();
        assert_eq!(&bom[header.data_start..], b"\n1 2 3 4 5 6 7 8 9\n");
        // a two-line ROOT, a pending End Site brace and an extra HIERARCHY word
        let fine = with("ROOT Hips Centre {", "ROOT Hips Centre\n{").replacen(
            "HIERARCHY",
            "hierarchy x",
            1,
        );
        assert_eq!(
            parse_header(fine.as_bytes()).unwrap().names[0],
            "Hips Centre"
        );
    }

    #[test]
    fn numbers_are_shown_as_python_formats_them() {
        for (value, shown) in [
            (1e-6, "1e-06"),
            (10.0, "10"),
            (0.1, "0.1"),
            (1e6, "1e+06"),
            (0.25, "0.25"),
            (123456.0, "123456"),
            (1234567.0, "1.23457e+06"),
            (-0.0001, "-0.0001"),
            (2e-5, "2e-05"),
        ] {
            assert_eq!(general(value), shown);
        }
        assert_eq!(quoted("it's"), "\"it's\"");
        assert_eq!(python_int("+0_3").as_deref(), Some("3"));
        assert_eq!(python_int("3_"), None);
    }
}
