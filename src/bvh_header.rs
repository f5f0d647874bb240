//! The HIERARCHY section and the MOTION header (`Frames:`, `Frame Time:`) of a BVH file, parsed from its
//! bytes: the fast path of `stylewarp.read_bvh`.
//!
//! It accepts exactly what the Python parser (`stylewarp.bvh._parse`) accepts on an ASCII header and gives
//! the same values, and declines (`None`) everything else: a header with a non-ASCII byte (the Python parser
//! decodes it and splits on Unicode whitespace), a number with an underscore (Python's `float` reads
//! `1_0`), and every malformed file. The caller then runs the Python parser, which gives its own result or
//! its error messages; so this parser never needs to explain a problem, only to never accept one.

use crate::bvh_motion::Channel;

/// The most frames a BVH file may declare (`stylewarp.bvh.MAX_FRAMES`).
pub const MAX_FRAMES: u64 = 100_000_000;
/// The most joint-frames (frames × joints) a BVH file may hold (`stylewarp.bvh.MAX_JOINT_FRAMES`).
pub const MAX_JOINT_FRAMES: u64 = 20_000_000;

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
    /// `Frame Time:` in seconds (finite, positive).
    pub frame_time: f64,
    /// Byte offset of the first MOTION data line (the end of the data when there is none).
    pub data_start: usize,
    /// Line number (1-based) of the first MOTION data line.
    pub first_data_line: usize,
}

/// A ROOT, JOINT or End Site while the hierarchy is parsed.
struct Node {
    name: String,
    parent: Option<usize>,
    offset: Option<[f64; 3]>,
    channels: Option<Vec<Channel>>,
    is_end_site: bool,
}

/// Whitespace as Python's `str.split()` sees it among ASCII characters (`\x1c`–`\x1f` included).
fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c | 0x1c..=0x1f)
}

/// The whitespace-separated tokens of one line (ASCII, checked by the caller).
fn tokens(line: &[u8]) -> Vec<&str> {
    line.split(|&b| is_space(b))
        .filter(|t| !t.is_empty())
        .filter_map(|t| std::str::from_utf8(t).ok())
        .collect()
}

/// Python's `float(token)` for an ASCII token without underscores, when it is finite.
fn finite_float(token: &str) -> Option<f64> {
    if token.contains('_') {
        return None;
    }
    token.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Exactly three finite numbers (an OFFSET line's).
fn three_floats(tokens: &[&str]) -> Option<[f64; 3]> {
    match tokens {
        [a, b, c] => Some([finite_float(a)?, finite_float(b)?, finite_float(c)?]),
        _ => None,
    }
}

/// The lines of `data` from byte `at` on: `(line number, start, content)`, split at `\n` only.
struct Lines<'a> {
    data: &'a [u8],
    at: usize,
    number: usize,
}

impl<'a> Iterator for Lines<'a> {
    type Item = (usize, &'a [u8]);

    fn next(&mut self) -> Option<Self::Item> {
        if self.at >= self.data.len() {
            return None;
        }
        let rest = &self.data[self.at..];
        let end = memchr::memchr(b'\n', rest).unwrap_or(rest.len());
        self.at += end + 1;
        self.number += 1;
        Some((self.number, &rest[..end]))
    }
}

/// The header of a BVH file's bytes `data`, or `None` when the Python parser must decide (a non-ASCII
/// header, an underscore in a number, or anything it would refuse).
///
/// ```
/// let text = b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 1 2\n CHANNELS 1 Zrotation\n End Site\n {\n  OFFSET 0 0 1\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n30\n";
/// let header = stylewarp::bvh_header::parse_header(text).unwrap();
/// assert_eq!((header.names[0].as_str(), header.n_frames, header.first_data_line), ("Hips", 1, 14));
/// assert_eq!(&text[header.data_start..], b"30\n");
/// assert!(stylewarp::bvh_header::parse_header(b"HIERARCHY\nROOT Hips\n").is_none());
/// ```
pub fn parse_header(data: &[u8]) -> Option<BvhHeader> {
    let mut lines = Lines {
        data,
        at: 0,
        number: 0,
    };
    let mut nodes: Vec<Node> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut pending: Option<usize> = None;
    let mut seen_hierarchy = false;
    let mut motion = false;
    for (_, line) in lines.by_ref() {
        if !line.is_ascii() {
            return None;
        }
        let words = tokens(line);
        let Some(&keyword) = words.first() else {
            continue;
        };
        if !seen_hierarchy {
            if !keyword.eq_ignore_ascii_case("HIERARCHY") {
                return None;
            }
            seen_hierarchy = true;
            continue;
        }
        if keyword == "MOTION" {
            motion = true;
            break;
        }
        if pending.is_some() && keyword != "{" {
            return None;
        }
        let top = stack.last().copied();
        match keyword {
            "ROOT" | "JOINT" => {
                let top_is_site = top.map(|t| nodes[t].is_end_site);
                if (keyword == "ROOT" && top.is_some())
                    || (keyword == "JOINT" && top_is_site.unwrap_or(true))
                {
                    return None;
                }
                let opens = words.last() == Some(&"{");
                let name_words = if opens {
                    &words[1..words.len() - 1]
                } else {
                    &words[1..]
                };
                if name_words.is_empty() {
                    return None;
                }
                nodes.push(Node {
                    name: name_words.join(" "),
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
                let t = top?;
                if words.get(1) != Some(&"Site") || nodes[t].is_end_site {
                    return None;
                }
                nodes.push(Node {
                    name: "End Site".into(),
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
                stack.push(pending.take()?);
            }
            "}" => {
                stack.pop()?;
            }
            "OFFSET" => {
                nodes[top?].offset = Some(three_floats(&words[1..])?);
            }
            "CHANNELS" => {
                let t = top?;
                if nodes[t].is_end_site {
                    return None;
                }
                let count_word = words.get(1)?;
                if count_word.contains('_') {
                    return None;
                }
                let count: i64 = count_word.parse().ok()?;
                let names = &words[2..];
                if i64::try_from(names.len()).ok()? != count {
                    return None;
                }
                let channels = names
                    .iter()
                    .map(|n| Channel::parse(n))
                    .collect::<Option<Vec<_>>>()?;
                if (1..channels.len()).any(|k| channels[..k].contains(&channels[k])) {
                    return None;
                }
                nodes[t].channels = Some(channels);
            }
            _ => return None,
        }
    }
    if !motion || !stack.is_empty() || pending.is_some() {
        return None;
    }
    let (n_frames, frame_time) = motion_header(&mut lines)?;
    let joints: Vec<usize> = (0..nodes.len())
        .filter(|&k| !nodes[k].is_end_site)
        .collect();
    if joints.is_empty() || (n_frames as u64).saturating_mul(joints.len() as u64) > MAX_JOINT_FRAMES
    {
        return None;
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
    };
    for node in nodes {
        let offset = node.offset?;
        let parent = node.parent.map(|p| index_of[p]);
        if node.is_end_site {
            header.end_sites.push((parent?, offset));
        } else {
            header.channels.push(node.channels?);
            header.names.push(node.name);
            header.parents.push(parent.map_or(-1, |p| p as i64));
            header.offsets.push(offset);
        }
    }
    let mut seen = std::collections::HashSet::with_capacity(header.names.len());
    if !header.names.iter().all(|name| seen.insert(name.as_str())) {
        return None; // joint names must be unique
    }
    Some(header)
}

/// `Frames:` and `Frame Time:` after MOTION (in either order, blank lines between), as the Python parser
/// reads them; `None` for anything else.
fn motion_header(lines: &mut Lines) -> Option<(usize, f64)> {
    let mut frames: Option<String> = None;
    let mut time: Option<Vec<String>> = None;
    while frames.is_none() || time.is_none() {
        let (_, line) = lines.next()?;
        if !line.is_ascii() {
            return None;
        }
        let spaced: Vec<u8> = line
            .iter()
            .flat_map(|&b| if b == b':' { vec![b':', b' '] } else { vec![b] })
            .collect();
        let words = tokens(&spaced);
        let Some(first) = words.first() else {
            continue;
        };
        if first.eq_ignore_ascii_case("frames:") && frames.is_none() {
            match &words[1..] {
                [count] => frames = Some((*count).to_owned()),
                _ => return None,
            }
        } else if words.len() >= 2
            && first.eq_ignore_ascii_case("frame")
            && words[1].eq_ignore_ascii_case("time:")
        {
            time = Some(words[2..].iter().map(|w| (*w).to_owned()).collect());
        } else {
            return None;
        }
    }
    let count = frames?;
    if !count.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let n_frames: u64 = count.parse().ok()?;
    if n_frames == 0 || n_frames > MAX_FRAMES {
        return None;
    }
    let frame_time = match time?.as_slice() {
        [t] => finite_float(t)?,
        _ => return None,
    };
    // The Python reader's FRAME_TIME_RANGE (1 µs to 10 s); anything else falls back to it for the message.
    (1e-6..=10.0)
        .contains(&frame_time)
        .then_some((usize::try_from(n_frames).ok()?, frame_time))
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
    fn anything_the_python_parser_would_refuse_or_read_otherwise_is_declined() {
        let with = |from: &str, to: &str| FILE.replacen(from, to, 1);
        for bad in [
            with("HIERARCHY", "HIERARCH"),
            with("OFFSET 1 2 3", "OFFSET 1 2"),
            with("OFFSET 1 2 3", "OFFSET 1 2 nan"),
            with("OFFSET 1 2 3", "OFFSET 1 2 1_0"),
            with("CHANNELS 3", "CHANNELS 2"),
            with("CHANNELS 3", "CHANNELS 3_0"),
            with(
                "Zrotation Xrotation Yrotation",
                "Zrotation Zrotation Yrotation",
            ),
            with(
                "Zrotation Xrotation Yrotation",
                "Zrotation Wrotation Yrotation",
            ),
            with("JOINT Spine", "JOINT Spïne"),
            with("JOINT Spine", "ROOT Spine"),
            with("JOINT Spine", "JOINT"),
            with("\t\t}\n\t}\n}", "\t\t}\n\t}\n"),
            with("\t\t}\n\t}\n}", "\t\t}\n\t}\n}\n}"),
            with("\t\t\tOFFSET 0 2 0\n", ""),
            with("Frames:2", "Frames: 0"),
            with("Frames:2", "Frames: 2 3"),
            with("Frames:2", "Frames: +2"),
            with("Frames:2", "Frames: 100000001"),
            with("Frame Time:\t0.25", "Frame Time: -1"),
            with("Frame Time:\t0.25", "Frame Time: 0.25 0.5"),
            with("Frame Time:\t0.25\n", ""),
            with("MOTION", "MOTIONS"),
            with("MOTION", "OFFSET 0 0 0\nMOTION"),
            with("JOINT Spine", "JOINT Hips Centre"),
            "".to_owned(),
        ] {
            assert!(parse_header(bad.as_bytes()).is_none(), "{bad:?}");
        }
        // the same file with a two-line ROOT, a pending End Site brace and an extra HIERARCHY word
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
}
