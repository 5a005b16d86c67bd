//! BVH writer (tab-indented hierarchy, one line per frame, 6 decimals).

use std::io::Write;
use std::path::Path;

use super::error::{BvhError, BvhProblem};
use super::{Bvh, BvhJoint};
use crate::io::atomic::atomic_write;

/// Writes `bvh` to `out`.
pub fn write_bvh(out: &mut impl Write, bvh: &Bvh) -> std::io::Result<()> {
    writeln!(out, "HIERARCHY")?;
    if !bvh.joints.is_empty() {
        write_joint(out, bvh, 0, 0)?;
    }
    writeln!(out, "MOTION")?;
    writeln!(out, "Frames: {}", bvh.frames())?;
    writeln!(out, "Frame Time: {:.6}", bvh.frame_time)?;
    let n = bvh.channel_count();
    let mut line = String::with_capacity(n * 12);
    for t in 0..bvh.frames() {
        line.clear();
        for (i, v) in bvh.frame(t).iter().enumerate() {
            if i > 0 {
                line.push(' ');
            }
            push_number(&mut line, *v);
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// Writes `bvh` to `path` atomically.
pub fn write_bvh_file(path: &Path, bvh: &Bvh) -> Result<(), BvhError> {
    atomic_write(path, |w| write_bvh(w, bvh))
        .map_err(|e| BvhError::new(BvhProblem::Io(e.to_string())).in_file(path))
}

/// `{:.6}` without a trailing run of zeros (keeps files small, parses the same).
fn push_number(line: &mut String, v: f32) {
    use std::fmt::Write as _;
    let v = if v == 0.0 { 0.0 } else { v };
    let start = line.len();
    let _ = write!(line, "{v:.6}");
    let trimmed = line[start..]
        .trim_end_matches('0')
        .trim_end_matches('.')
        .len();
    line.truncate(start + trimmed.max(1));
}

fn write_joint(out: &mut impl Write, bvh: &Bvh, j: usize, depth: usize) -> std::io::Result<()> {
    let joint: &BvhJoint = &bvh.joints[j];
    let pad = "\t".repeat(depth);
    let kw = if joint.parent.is_none() {
        "ROOT"
    } else {
        "JOINT"
    };
    writeln!(out, "{pad}{kw} {}", joint.name)?;
    writeln!(out, "{pad}{{")?;
    let o = joint.offset;
    writeln!(out, "{pad}\tOFFSET {:.6} {:.6} {:.6}", o.x, o.y, o.z)?;
    let names: Vec<&str> = joint.channels.iter().map(|c| c.name()).collect();
    writeln!(out, "{pad}\tCHANNELS {} {}", names.len(), names.join(" "))?;
    for c in (0..bvh.joints.len()).filter(|&c| bvh.joints[c].parent == Some(j)) {
        write_joint(out, bvh, c, depth + 1)?;
    }
    if let Some(e) = joint.end_site {
        writeln!(out, "{pad}\tEnd Site")?;
        writeln!(out, "{pad}\t{{")?;
        writeln!(out, "{pad}\t\tOFFSET {:.6} {:.6} {:.6}", e.x, e.y, e.z)?;
        writeln!(out, "{pad}\t}}")?;
    }
    writeln!(out, "{pad}}}")
}
