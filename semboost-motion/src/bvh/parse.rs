//! BVH parser: hierarchy by tokens, motion one line per frame, every error with its line.
//!
//! Untrusted input (issue #18): the hierarchy is walked with an explicit stack, not recursion, so
//! a file nested tens of thousands deep is an error naming [`MAX_BVH_DEPTH`] instead of a stack
//! overflow; joints are capped at [`MAX_BVH_JOINTS`] and frames at [`MAX_MOTION_FRAMES`], and no
//! buffer is sized from a declared count before the data for it is there.

use std::path::Path;

use glam::Vec3;

use super::error::{BvhError, BvhProblem};
use super::{Bvh, BvhJoint, Channel};
use crate::limits::{
    MAX_BVH_DEPTH, MAX_BVH_JOINTS, MAX_BVH_JOINT_FRAMES, MAX_FILE_BYTES, MAX_MOTION_FRAMES,
};

/// Most channels a joint can usefully have (three positions, three rotations); only sizes the
/// first allocation, a longer (invalid) list still parses to its error.
const CHANNELS_PER_JOINT: usize = 6;

/// Reads and parses a BVH file.
pub fn read_bvh(path: &Path) -> Result<Bvh, BvhError> {
    let io = |e: std::io::Error| BvhError::new(BvhProblem::Io(e.to_string())).in_file(path);
    let size = std::fs::metadata(path).map_err(io)?.len();
    if size > MAX_FILE_BYTES {
        return Err(io(std::io::Error::other(format!(
            "{size} bytes; files over {MAX_FILE_BYTES} bytes are not read"
        ))));
    }
    let bytes = std::fs::read(path).map_err(io)?;
    let text = String::from_utf8_lossy(&bytes);
    parse_bvh(&text).map_err(|e| e.in_file(path))
}

/// Whitespace-separated tokens with 1-based line numbers.
struct Tokens<'a> {
    items: Vec<(usize, &'a str)>,
    pos: usize,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self, expected: &str) -> Result<(usize, &'a str), BvhError> {
        match self.items.get(self.pos) {
            Some(&item) => {
                self.pos += 1;
                Ok(item)
            }
            None => Err(BvhError::at(
                self.last_line,
                BvhProblem::UnexpectedEnd {
                    expected: expected.into(),
                },
            )),
        }
    }

    fn expect(&mut self, word: &str) -> Result<usize, BvhError> {
        let (line, tok) = self.next(&format!("{word:?}"))?;
        if tok.eq_ignore_ascii_case(word) {
            Ok(line)
        } else {
            Err(syntax(line, &format!("{word:?}"), tok))
        }
    }

    fn number(&mut self, what: &str) -> Result<f32, BvhError> {
        let (line, tok) = self.next(what)?;
        parse_number(line, tok)
    }
}

fn syntax(line: usize, expected: &str, found: &str) -> BvhError {
    BvhError::at(
        line,
        BvhProblem::Syntax {
            expected: expected.into(),
            found: found.into(),
        },
    )
}

fn parse_number(line: usize, tok: &str) -> Result<f32, BvhError> {
    let v: f32 = tok.parse().map_err(|_| {
        BvhError::at(
            line,
            BvhProblem::Number {
                token: tok.to_string(),
            },
        )
    })?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(BvhError::at(line, BvhProblem::NonFinite(v)))
    }
}

/// Parses BVH text.
pub fn parse_bvh(text: &str) -> Result<Bvh, BvhError> {
    // Editors on Windows start UTF-8 files with a byte-order mark; it is not part of `HIERARCHY`.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines: Vec<&str> = text.lines().collect();
    let motion_line = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("MOTION"))
        .ok_or_else(|| {
            BvhError::at(
                lines.len().max(1),
                BvhProblem::UnexpectedEnd {
                    expected: "MOTION".into(),
                },
            )
        })?;
    let items: Vec<(usize, &str)> = lines[..motion_line]
        .iter()
        .enumerate()
        .flat_map(|(i, l)| l.split_whitespace().map(move |t| (i + 1, t)))
        .collect();
    let mut tokens = Tokens {
        items,
        pos: 0,
        last_line: motion_line + 1,
    };
    tokens.expect("HIERARCHY")?;
    let mut joints = Vec::new();
    let (line, root_kw) = tokens.next("ROOT")?;
    if !root_kw.eq_ignore_ascii_case("ROOT") {
        return Err(syntax(line, "ROOT", root_kw));
    }
    parse_hierarchy(&mut tokens, &mut joints)?;
    if let Some(&(line, tok)) = tokens.items.get(tokens.pos) {
        return Err(syntax(
            line,
            "MOTION after the root joint's closing brace",
            tok,
        ));
    }
    if joints.is_empty() {
        return Err(BvhError::new(BvhProblem::NoJoints));
    }
    let (frames, frame_time, motion) = parse_motion(&lines, motion_line, &joints)?;
    let bvh = Bvh {
        joints,
        frame_time,
        motion,
    };
    debug_assert_eq!(bvh.frames(), frames);
    Ok(bvh)
}

/// Parses the hierarchy after `ROOT`: joints depth-first, each `name { OFFSET … CHANNELS …
/// children }`, with the open joints on an explicit stack (depth-checked, no recursion).
fn parse_hierarchy(tokens: &mut Tokens<'_>, joints: &mut Vec<BvhJoint>) -> Result<(), BvhError> {
    let root = parse_joint_header(tokens, joints, None)?;
    let mut open = vec![root];
    // End sites count towards MAX_BVH_JOINTS like joints (each is a node of the hierarchy).
    let mut end_sites = 0;
    while let Some(&index) = open.last() {
        let (line, tok) = tokens.next("JOINT, End Site or }")?;
        if tok == "}" {
            open.pop();
            continue;
        }
        let is_joint = tok.eq_ignore_ascii_case("JOINT");
        if !is_joint && !tok.eq_ignore_ascii_case("End") {
            return Err(syntax(line, "JOINT, End Site or }", tok));
        }
        if joints.len() + end_sites >= MAX_BVH_JOINTS {
            return Err(BvhError::at(
                line,
                BvhProblem::TooManyJoints {
                    max: MAX_BVH_JOINTS,
                },
            ));
        }
        if is_joint {
            if open.len() >= MAX_BVH_DEPTH {
                return Err(BvhError::at(
                    line,
                    BvhProblem::TooDeep { max: MAX_BVH_DEPTH },
                ));
            }
            open.push(parse_joint_header(tokens, joints, Some(index))?);
        } else {
            joints[index].end_site = Some(parse_end_site(tokens)?);
            end_sites += 1;
        }
    }
    Ok(())
}

/// Parses `name { OFFSET x y z CHANNELS n …` after `ROOT`/`JOINT`, adds the joint and returns
/// its index; the children and the closing brace are left to [`parse_hierarchy`].
fn parse_joint_header(
    tokens: &mut Tokens<'_>,
    joints: &mut Vec<BvhJoint>,
    parent: Option<usize>,
) -> Result<usize, BvhError> {
    let (line, name) = tokens.next("joint name")?;
    if name == "{" {
        return Err(syntax(line, "joint name", name));
    }
    if joints.iter().any(|j| j.name == name) {
        return Err(BvhError::at(line, BvhProblem::DuplicateJoint(name.into())));
    }
    tokens.expect("{")?;
    tokens.expect("OFFSET")?;
    let offset = parse_vec3(tokens)?;
    let channels = parse_channels(tokens)?;
    joints.push(BvhJoint {
        name: name.to_string(),
        parent,
        offset,
        channels,
        end_site: None,
    });
    Ok(joints.len() - 1)
}

/// The three numbers of an `OFFSET`.
fn parse_vec3(tokens: &mut Tokens<'_>) -> Result<Vec3, BvhError> {
    Ok(Vec3::new(
        tokens.number("OFFSET x")?,
        tokens.number("OFFSET y")?,
        tokens.number("OFFSET z")?,
    ))
}

/// `Site { OFFSET x y z }` after `End`: the end site's offset.
fn parse_end_site(tokens: &mut Tokens<'_>) -> Result<Vec3, BvhError> {
    tokens.expect("Site")?;
    tokens.expect("{")?;
    tokens.expect("OFFSET")?;
    let end = parse_vec3(tokens)?;
    tokens.expect("}")?;
    Ok(end)
}

/// `CHANNELS n name…`: the listed channels, which must number `n`.
fn parse_channels(tokens: &mut Tokens<'_>) -> Result<Vec<Channel>, BvhError> {
    let (line, kw) = tokens.next("CHANNELS")?;
    if !kw.eq_ignore_ascii_case("CHANNELS") {
        return Err(syntax(line, "CHANNELS", kw));
    }
    let (count_line, count_tok) = tokens.next("channel count")?;
    let declared: usize = count_tok.parse().map_err(|_| {
        BvhError::at(
            count_line,
            BvhProblem::Number {
                token: count_tok.into(),
            },
        )
    })?;
    let mut channels = Vec::with_capacity(declared.min(CHANNELS_PER_JOINT));
    while let Some(&(l, tok)) = tokens.items.get(tokens.pos) {
        // Channel names follow on the same line; stop at the next keyword.
        match Channel::from_name(tok) {
            Some(c) if channels.len() < declared || l == count_line => {
                channels.push(c);
                tokens.pos += 1;
            }
            Some(_) => break,
            None if l == count_line => {
                return Err(BvhError::at(
                    l,
                    BvhProblem::UnknownChannel { name: tok.into() },
                ))
            }
            None => break,
        }
    }
    if channels.len() != declared {
        return Err(BvhError::at(
            count_line,
            BvhProblem::ChannelDeclaration {
                declared,
                listed: channels.len(),
            },
        ));
    }
    Ok(channels)
}

/// Parses `Frames:`, `Frame Time:` and the frame lines after line index `motion_line`.
fn parse_motion(
    lines: &[&str],
    motion_line: usize,
    joints: &[BvhJoint],
) -> Result<(usize, f64, Vec<f32>), BvhError> {
    let channels: usize = joints.iter().map(|j| j.channels.len()).sum();
    let mut rest = lines
        .iter()
        .enumerate()
        .skip(motion_line + 1)
        .filter(|(_, l)| !l.trim().is_empty());
    let (i, frames_line) = rest.next().ok_or_else(|| {
        BvhError::at(
            motion_line + 1,
            BvhProblem::UnexpectedEnd {
                expected: "Frames:".into(),
            },
        )
    })?;
    let declared = header_value(i + 1, frames_line, "Frames:")?;
    let declared: usize = declared.parse().map_err(|_| {
        BvhError::at(
            i + 1,
            BvhProblem::Number {
                token: declared.into(),
            },
        )
    })?;
    let (i, time_line) = rest.next().ok_or_else(|| {
        BvhError::at(
            lines.len(),
            BvhProblem::UnexpectedEnd {
                expected: "Frame Time:".into(),
            },
        )
    })?;
    let time_tok = header_value(i + 1, time_line, "Frame Time:")?;
    let frame_time: f64 = time_tok.parse().map_err(|_| {
        BvhError::at(
            i + 1,
            BvhProblem::Number {
                token: time_tok.into(),
            },
        )
    })?;
    if !(frame_time.is_finite() && frame_time > 0.0) {
        return Err(BvhError::at(i + 1, BvhProblem::FrameTime(frame_time)));
    }
    if declared > MAX_MOTION_FRAMES {
        return Err(BvhError::at(
            i + 1,
            BvhProblem::DeclaredFrames {
                declared,
                max: MAX_MOTION_FRAMES,
            },
        ));
    }
    let joint_frames = declared.saturating_mul(joints.len());
    if joint_frames > MAX_BVH_JOINT_FRAMES {
        return Err(BvhError::at(
            i + 1,
            BvhProblem::TooManyJointFrames {
                joints: joints.len(),
                frames: declared,
                product: joint_frames,
                max: MAX_BVH_JOINT_FRAMES,
            },
        ));
    }
    // Sized by the frames actually present (one per remaining line at most), not by `Frames:`.
    let present = lines.len().saturating_sub(i + 1).min(declared);
    let mut motion = Vec::with_capacity(present.saturating_mul(channels));
    let mut found = 0;
    for (i, line) in rest {
        let before = motion.len();
        for tok in line.split_whitespace() {
            motion.push(parse_number(i + 1, tok)?);
        }
        let n = motion.len() - before;
        if n != channels {
            return Err(BvhError::at(
                i + 1,
                BvhProblem::ChannelCount {
                    frame: found,
                    expected: channels,
                    found: n,
                },
            ));
        }
        found += 1;
    }
    if found != declared {
        return Err(BvhError::at(
            lines.len(),
            BvhProblem::FrameCount { declared, found },
        ));
    }
    Ok((found, frame_time, motion))
}

/// The value after a `key` like `Frames:` or `Frame Time:` (spacing-tolerant).
fn header_value<'a>(line_no: usize, line: &'a str, key: &str) -> Result<&'a str, BvhError> {
    let squashed: String = line.split_whitespace().collect::<Vec<_>>().join(" ");
    let key_len = key.len();
    // `get`: the key's length need not fall on a character boundary of the line.
    let starts_with_key = squashed
        .get(..key_len)
        .is_some_and(|head| head.eq_ignore_ascii_case(key));
    if squashed.len() > key_len && starts_with_key {
        let value = line.trim_start();
        // Skip the key's words in the original line.
        let words = key.split_whitespace().count();
        let mut parts = value.split_whitespace();
        for _ in 0..words {
            parts.next();
        }
        return parts
            .next()
            .ok_or_else(|| syntax(line_no, key, line.trim()));
    }
    Err(syntax(line_no, key, line.trim()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_byte_order_mark_is_skipped() {
        let text = "\u{feff}HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\nMOTION\nFrames: 1\nFrame Time: 0.05\n0 1 2\n";
        let bvh = parse_bvh(text).unwrap();
        assert_eq!((bvh.joints.len(), bvh.frames()), (1, 1));
    }

    const ROOT_HEADER: &str =
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n";

    /// A root with `depth - 1` nested joints (one channel each) and one frame.
    fn nested(depth: usize) -> String {
        let mut text = String::from(ROOT_HEADER);
        for i in 1..depth {
            text.push_str(&format!(
                "JOINT J{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n"
            ));
        }
        text.push_str(&"}\n".repeat(depth));
        text.push_str(&format!(
            "MOTION\nFrames: 1\nFrame Time: 0.05\n0 0 0{}\n",
            " 0".repeat(depth - 1)
        ));
        text
    }

    #[test]
    fn nesting_up_to_the_depth_limit_parses() {
        let bvh = parse_bvh(&nested(MAX_BVH_DEPTH)).unwrap();
        assert_eq!(bvh.joints.len(), MAX_BVH_DEPTH);
        assert_eq!(
            bvh.joints[MAX_BVH_DEPTH - 1].parent,
            Some(MAX_BVH_DEPTH - 2)
        );
    }

    /// A hierarchy 50 000 deep (issue #18: it overflowed the stack of `bvh import`) is an error
    /// at the first joint past the limit.
    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        for depth in [MAX_BVH_DEPTH + 1, 50_000] {
            let err = parse_bvh(&nested(depth)).unwrap_err();
            assert_eq!(err.problem, BvhProblem::TooDeep { max: MAX_BVH_DEPTH });
            // Root header is lines 1-5; joint k (1-based) starts on line 5 + 4(k-1) + 1.
            assert_eq!(err.line, Some(6 + 4 * (MAX_BVH_DEPTH - 1)));
        }
    }

    #[test]
    fn too_many_joints_is_an_error() {
        let mut text = String::from(ROOT_HEADER);
        for i in 0..MAX_BVH_JOINTS {
            text.push_str(&format!("JOINT J{i}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n}}\n"));
        }
        text.push_str("}\nMOTION\nFrames: 0\nFrame Time: 0.05\n");
        let err = parse_bvh(&text).unwrap_err();
        assert_eq!(
            err.problem,
            BvhProblem::TooManyJoints {
                max: MAX_BVH_JOINTS
            }
        );
    }

    /// `Frames:` far beyond the limit (or beyond memory) is refused before anything is sized
    /// from it; a count within the limit but without the frames is the usual count mismatch.
    #[test]
    fn declared_frames_are_checked_before_allocating() {
        let two_joints = nested(2).replace("Frames: 1", "Frames: FRAMES");
        for frames in ["1000000000000000000", "200001"] {
            let err = parse_bvh(&two_joints.replace("FRAMES", frames)).unwrap_err();
            assert_eq!(
                err.problem,
                BvhProblem::DeclaredFrames {
                    declared: frames.parse().unwrap(),
                    max: MAX_MOTION_FRAMES
                }
            );
        }
        let err = parse_bvh(&two_joints.replace("FRAMES", "200000")).unwrap_err();
        assert_eq!(
            err.problem,
            BvhProblem::FrameCount {
                declared: 200_000,
                found: 1
            }
        );
    }

    /// A huge CHANNELS count does not size an allocation either.
    #[test]
    fn huge_channel_count_is_a_declaration_error() {
        let text = nested(1).replace("CHANNELS 3", "CHANNELS 1000000000000000000");
        let err = parse_bvh(&text).unwrap_err();
        assert_eq!(
            err.problem,
            BvhProblem::ChannelDeclaration {
                declared: 1_000_000_000_000_000_000,
                listed: 3
            }
        );
    }

    /// Fuzzing found these: a multi-byte character across the end of the `Frames:` or
    /// `Frame Time:` key panicked the header check (a slice inside a character).
    #[test]
    fn multibyte_character_in_a_motion_key_is_a_syntax_error() {
        let text = nested(1);
        for (from, to, line) in [
            ("Frames:", "Frame€ 1", 8),
            ("Frame Time:", "Frame Tim€ 0.05", 9),
        ] {
            let bad = text.replacen(
                &format!("{from} {}", if line == 8 { "1" } else { "0.05" }),
                to,
                1,
            );
            let err = parse_bvh(&bad).unwrap_err();
            assert_eq!(err.line, Some(line), "{to}");
            assert!(
                matches!(&err.problem, BvhProblem::Syntax { expected, found } if expected == from && found == to),
                "{err}"
            );
        }
    }
}
