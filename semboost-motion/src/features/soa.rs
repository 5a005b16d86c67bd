//! The `process_file` pipeline of [`super::hml263`] (retargeting, canonicalisation, smoothed
//! facing, IK and the feature blocks) on a clip stored by coordinate: every joint coordinate is
//! one contiguous run of frames, so each step is a loop over frames with loop-invariant bone
//! constants, which the compiler vectorises. The per-frame formulas are the reference's
//! (HumanML3D `motion_representation.ipynb`, `common/skeleton.py`); where this file takes a
//! shortcut, the comment says why it gives the same rotation.

use glam::{DQuat, DVec3};

use super::error::FeatureError;
use super::layout_263 as layout;
use super::pose::{
    bone_rotation, initial_facing_rotation, offsets_of_pose, Pose64, BONES, FORWARD_SMOOTHING_SIGMA,
};
use crate::features::Features;
use crate::quaternion::q64::{qbetween, qinv, qmul, qrot, quat_to_cont6d, quat_to_matrix};
use crate::skeleton::{
    FACE_JOINTS, JOINTS, LEFT_FOOT_JOINTS, LEG_LENGTH_JOINTS, RAW_OFFSETS, RIGHT_FOOT_JOINTS,
};
use crate::smoothing::{gaussian_filter1d_channel, gaussian_kernel};

/// Joint positions of a clip by coordinate: `coords[c][joint * frames + t]`.
#[derive(Default)]
pub(super) struct ClipSoa {
    frames: usize,
    coords: [Vec<f64>; 3],
}

/// Longest clip (frames) whose buffers a thread keeps for the next clip (100 s at 20 fps, a
/// few MB); longer clips get buffers of their own.
const MAX_KEPT_FRAMES: usize = 2000;

/// Buffers reused from clip to clip on one thread, so that a clip costs no allocations (and
/// no page faults) beyond its output.
#[derive(Default)]
pub(super) struct Scratch {
    /// The clip being converted (retargeted, then canonical).
    pub clip: ClipSoa,
    work: Work,
}

/// Everything in [`Scratch`] except the clip.
#[derive(Default)]
struct Work {
    forward: [Vec<f64>; 3],
    smooth: [Vec<f64>; 3],
    padded: Vec<f64>,
    roots: Vec<DQuat>,
    yaw: YawMatrices,
    root_runs: QuatRuns,
    prev: QuatRuns,
    cont6d: [Vec<f64>; 6],
}

/// Runs `f` with this thread's [`Scratch`] (a fresh one for very long clips or re-entry).
pub(super) fn with_scratch<R>(frames: usize, f: impl FnOnce(&mut Scratch) -> R) -> R {
    thread_local! {
        static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::default();
    }
    if frames > MAX_KEPT_FRAMES {
        return f(&mut Scratch::default());
    }
    SCRATCH.with(|cell| match cell.try_borrow_mut() {
        Ok(mut scratch) => f(&mut scratch),
        Err(_) => f(&mut Scratch::default()),
    })
}

impl ClipSoa {
    /// Sized for `frames` frames; the contents are left for the caller to overwrite.
    fn reset(&mut self, frames: usize) {
        self.frames = frames;
        for coord in &mut self.coords {
            coord.resize(JOINTS * frames, 0.0);
        }
    }

    /// Coordinate `c` of joint `j` over all frames.
    fn run(&self, c: usize, j: usize) -> &[f64] {
        &self.coords[c][j * self.frames..(j + 1) * self.frames]
    }

    fn at(&self, t: usize, j: usize) -> DVec3 {
        let i = j * self.frames + t;
        DVec3::new(self.coords[0][i], self.coords[1][i], self.coords[2][i])
    }

    pub(super) fn pose(&self, t: usize) -> Pose64 {
        std::array::from_fn(|j| self.at(t, j))
    }

    pub(super) fn to_poses(&self) -> Vec<Pose64> {
        (0..self.frames).map(|t| self.pose(t)).collect()
    }
}

/// Coordinate runs of joints `read` and `write` (different joints) of one coordinate array.
fn read_write(coord: &mut [f64], frames: usize, read: usize, write: usize) -> (&[f64], &mut [f64]) {
    if read < write {
        let (lo, hi) = coord.split_at_mut(write * frames);
        (&lo[read * frames..][..frames], &mut hi[..frames])
    } else {
        let (lo, hi) = coord.split_at_mut(read * frames);
        (&hi[..frames], &mut lo[write * frames..][..frames])
    }
}

/// The factor `uniform_skeleton` scales root positions by: the target's leg length over the
/// source's (frame 0's offsets).
pub(super) fn root_scale(src0: &Pose64, tgt_offsets: &[DVec3; JOINTS]) -> f64 {
    let leg = |o: &[DVec3; JOINTS]| {
        let (a, b) = LEG_LENGTH_JOINTS;
        o[a].abs().max_element() + o[b].abs().max_element()
    };
    leg(tgt_offsets) / leg(&offsets_of_pose(src0))
}

/// Reference `uniform_skeleton`: IK on the source, FK with the target offsets, root scaled by
/// the ratio of the leg lengths. `joint(frame, j)` reads the source (of any stored type).
pub(super) fn retarget<P>(
    positions: &[P],
    joint: impl Fn(&P, usize) -> DVec3,
    target: &[[f32; 3]; JOINTS],
    out: &mut ClipSoa,
) {
    let frames = positions.len();
    let src0: Pose64 = std::array::from_fn(|j| joint(&positions[0], j));
    let tgt_offsets: [DVec3; JOINTS] = target.map(|o| DVec3::from_array(o.map(f64::from)));
    let scale = root_scale(&src0, &tgt_offsets);
    // Target bones that point along their raw direction (all of TARGET_OFFSETS) have a closed form.
    let along_raw: [Option<f64>; JOINTS] = std::array::from_fn(|j| {
        let u = DVec3::from_array(RAW_OFFSETS[j].map(f64::from));
        let len = tgt_offsets[j].length();
        (j > 0 && (u * len - tgt_offsets[j]).length() <= 1e-12 * len.max(1.0)).then_some(len)
    });
    out.reset(frames);
    for (c, coord) in out.coords.iter_mut().enumerate() {
        for (o, frame) in coord[..frames].iter_mut().zip(positions) {
            *o = joint(frame, 0)[c] * scale;
        }
    }
    // IK followed by FK places each bone at `qrot(R, offset)` with the chain's accumulated
    // rotation R = R_prev · (R_prev⁻¹ · rot_u_v) = rot_u_v, and the root quaternion cancels; so
    // the bone rotation alone gives the same positions without the quaternion chain.
    for &(parent, child, _) in &BONES {
        let [xs, ys, zs] = &mut out.coords;
        let (px, cx) = read_write(xs, frames, parent, child);
        let (py, cy) = read_write(ys, frames, parent, child);
        let (pz, cz) = read_write(zs, frames, parent, child);
        for (t, frame) in positions.iter().enumerate() {
            let bone = joint(frame, child) - joint(frame, parent);
            let placed = match along_raw[child] {
                // qrot(qbetween(u, v̂), u·len) = v̂·len.
                Some(len) => bone * (len / bone.length()),
                None => qrot(bone_rotation(child, bone), tgt_offsets[child]),
            };
            cx[t] = px[t] + placed.x;
            cy[t] = py[t] + placed.y;
            cz[t] = pz[t] + placed.z;
        }
    }
}

/// The transform [`canonicalize`] applies, p ↦ facing · (p − shift): the floor (lowest joint
/// height over the clip) and frame 0's root XZ in `shift`, and the rotation turning frame 0's
/// facing onto +Z.
pub(super) fn canonical_transform(clip: &ClipSoa) -> Result<(DQuat, DVec3), FeatureError> {
    let floor_height = clip.coords[1].iter().copied().fold(f64::INFINITY, f64::min);
    let init = clip.pose(0);
    let shift = DVec3::new(init[0].x, floor_height, init[0].z);
    Ok((initial_facing_rotation(&init)?, shift))
}

/// Puts the clip on the floor, the frame-0 root at the XZ origin and frame 0 facing +Z, in
/// place; returns the floor height.
pub(super) fn canonicalize(clip: &mut ClipSoa) -> Result<f64, FeatureError> {
    let (facing, shift) = canonical_transform(clip)?;
    let floor_height = shift.y;
    let m = quat_to_matrix(facing);
    let [xs, ys, zs] = &mut clip.coords;
    // A rotation about Y (a horizontal facing turned onto +Z) leaves y alone and mixes x and z:
    // the zero entries contribute nothing, so only four products per joint.
    let about_y = m.y_axis == DVec3::Y && m.x_axis.y == 0.0 && m.z_axis.y == 0.0;
    if about_y {
        let (xx, zx, xz, zz) = (m.x_axis.x, m.z_axis.x, m.x_axis.z, m.z_axis.z);
        for (x, z) in xs.iter_mut().zip(zs.iter_mut()) {
            let (dx, dz) = (*x - shift.x, *z - shift.z);
            (*x, *z) = (xx * dx + zx * dz, xz * dx + zz * dz);
        }
        for y in ys.iter_mut() {
            *y -= shift.y;
        }
    } else {
        for ((x, y), z) in xs.iter_mut().zip(ys.iter_mut()).zip(zs.iter_mut()) {
            let p = m * (DVec3::new(*x, *y, *z) - shift);
            (*x, *y, *z) = (p.x, p.y, p.z);
        }
    }
    Ok(floor_height)
}

/// Per-frame root rotations of the IK with the smoothed forward (frame 0: identity, a quirk of
/// the reference), i.e. world → facing +Z, into `work.roots`.
fn root_rotations(global: &ClipSoa, work: &mut Work) -> Result<(), FeatureError> {
    // The reference unpacks face_joint_indx [r_hip, l_hip, r_sdr, l_sdr] as l_hip, r_hip, ...:
    let [l_hip, r_hip, sdr_r, sdr_l] = FACE_JOINTS;
    let frames = global.frames;
    for channel in &mut work.forward {
        channel.clear();
    }
    for t in 0..frames {
        let p = |j| global.at(t, j);
        let across = (p(r_hip) - p(l_hip)) + (p(sdr_r) - p(sdr_l));
        let f = DVec3::Y.cross(across / across.length());
        for (c, channel) in work.forward.iter_mut().enumerate() {
            channel.push(f[c]);
        }
    }
    thread_local! {
        static KERNEL: Vec<f64> = gaussian_kernel(FORWARD_SMOOTHING_SIGMA);
    }
    KERNEL.with(|k| {
        for (s, f) in work.smooth.iter_mut().zip(&work.forward) {
            gaussian_filter1d_channel(f, k, &mut work.padded, s);
        }
    });
    work.roots.clear();
    for t in 0..frames {
        let f = DVec3::new(work.smooth[0][t], work.smooth[1][t], work.smooth[2][t]);
        let fwd = f / f.length();
        if !fwd.is_finite() {
            return Err(FeatureError::Degenerate {
                frame: t,
                reason: "no facing direction",
            });
        }
        work.roots.push(if t == 0 {
            DQuat::IDENTITY
        } else {
            qbetween(fwd, DVec3::Z)
        });
    }
    Ok(())
}

/// The rotation about Y of each root quaternion as the four matrix entries that act on X and Z
/// (`x' = xx·x + zx·z`, `z' = xz·x + zz·z`, `y' = y`). The roots turn a horizontal facing onto
/// +Z, so their x and z parts are exactly zero and the other matrix entries exactly 0 or 1:
/// these four give the same numbers as the full matrix product.
#[derive(Default)]
struct YawMatrices {
    xx: Vec<f64>,
    zx: Vec<f64>,
    xz: Vec<f64>,
    zz: Vec<f64>,
}

impl YawMatrices {
    fn set(&mut self, roots: &[DQuat]) {
        for v in [&mut self.xx, &mut self.zx, &mut self.xz, &mut self.zz] {
            v.clear();
        }
        for m in roots.iter().map(|&q| quat_to_matrix(q)) {
            self.xx.push(m.x_axis.x);
            self.zx.push(m.z_axis.x);
            self.xz.push(m.x_axis.z);
            self.zz.push(m.z_axis.z);
        }
    }
}

/// Start of the local velocities in a row of width `DIM` (263 or 269): the last 66 + 4 values.
const fn vel_start(dim: usize) -> usize {
    let (vel, contacts) = (layout::LOCAL_VEL, layout::FOOT_CONTACT);
    dim - (vel.end - vel.start) - (contacts.end - contacts.start)
}

/// Writes every block of `DIM`-wide rows ((T − 1) of them) from the canonical positions in
/// `scratch.clip`, HumanML3D's IK block only with `ik_block` (the 269 rotations are the
/// caller's).
pub(super) fn assemble<const DIM: usize>(
    out: &mut Features,
    scratch: &mut Scratch,
    feet_thre: f64,
    ik_block: bool,
) -> Result<(), FeatureError> {
    let (global, work) = (&scratch.clip, &mut scratch.work);
    let rows = global.frames - 1;
    let (out, rest) = out.data.as_chunks_mut::<DIM>();
    debug_assert!(rest.is_empty() && out.len() == rows);
    root_rotations(global, work)?;
    work.yaw.set(&work.roots[..rows]);
    root_and_contacts(out, global, &work.roots, feet_thre);
    joint_blocks(out, global, &work.yaw);
    if ik_block {
        self::ik_block(out, global, work);
    }
    Ok(())
}

/// Rotation velocity, XZ velocity in the facing frame, root height and the foot contacts.
fn root_and_contacts<const DIM: usize>(
    out: &mut [[f32; DIM]],
    global: &ClipSoa,
    roots: &[DQuat],
    feet_thre: f64,
) {
    let [la, lt] = LEFT_FOOT_JOINTS;
    let [ra, rt] = RIGHT_FOOT_JOINTS;
    for (t, dst) in out.iter_mut().enumerate() {
        let (r0, r1) = (roots[t], roots[t + 1]);
        let r_vel = qmul(r1, qinv(r0));
        let (root0, root1) = (global.at(t, 0), global.at(t + 1, 0));
        let velocity = qrot(r1, root1 - root0);
        dst[..layout::RIC.start].copy_from_slice(&[
            r_vel.y.asin() as f32,
            velocity.x as f32,
            velocity.z as f32,
            root0.y as f32,
        ]);
        let contact =
            |j: usize| (global.at(t + 1, j) - global.at(t, j)).length_squared() < feet_thre;
        for (d, j) in dst[DIM - 4..].iter_mut().zip([la, lt, ra, rt]) {
            *d = if contact(j) { 1.0 } else { 0.0 };
        }
    }
}

/// Per joint: the root-relative position (joints 1..21) and the displacement to the next frame
/// (joints 0..21), both in the facing frame of the row's first frame.
fn joint_blocks<const DIM: usize>(out: &mut [[f32; DIM]], global: &ClipSoa, yaw: &YawMatrices) {
    let rows = out.len();
    let (rx, rz) = (&global.run(0, 0)[..rows], &global.run(2, 0)[..rows]);
    let (xx, zx) = (&yaw.xx[..rows], &yaw.zx[..rows]);
    let (xz, zz) = (&yaw.xz[..rows], &yaw.zz[..rows]);
    for j in 0..JOINTS {
        let (x, y, z) = (global.run(0, j), global.run(1, j), global.run(2, j));
        let (x0, y0, z0) = (&x[..rows], &y[..rows], &z[..rows]);
        let (x1, y1, z1) = (&x[1..=rows], &y[1..=rows], &z[1..=rows]);
        let vel = vel_start(DIM) + 3 * j;
        for (t, dst) in out.iter_mut().enumerate() {
            let (dx, dy, dz) = (x1[t] - x0[t], y1[t] - y0[t], z1[t] - z0[t]);
            dst[vel] = (xx[t] * dx + zx[t] * dz) as f32;
            dst[vel + 1] = dy as f32;
            dst[vel + 2] = (xz[t] * dx + zz[t] * dz) as f32;
        }
        if j == 0 {
            continue;
        }
        let ric = layout::RIC.start + 3 * (j - 1);
        for (t, dst) in out.iter_mut().enumerate() {
            let (dx, dz) = (x0[t] - rx[t], z0[t] - rz[t]);
            dst[ric] = (xx[t] * dx + zx[t] * dz) as f32;
            dst[ric + 1] = y0[t] as f32;
            dst[ric + 2] = (xz[t] * dx + zz[t] * dz) as f32;
        }
    }
}

/// A quaternion per frame, by component.
#[derive(Default)]
struct QuatRuns {
    w: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl QuatRuns {
    fn set(&mut self, q: &[DQuat]) {
        for v in [&mut self.w, &mut self.x, &mut self.y, &mut self.z] {
            v.clear();
        }
        self.w.extend(q.iter().map(|q| q.w));
        self.x.extend(q.iter().map(|q| q.x));
        self.y.extend(q.iter().map(|q| q.y));
        self.z.extend(q.iter().map(|q| q.z));
    }

    fn copy_from(&mut self, other: &Self) {
        for (dst, src) in [
            (&mut self.w, &other.w),
            (&mut self.x, &other.x),
            (&mut self.y, &other.y),
            (&mut self.z, &other.z),
        ] {
            dst.clear();
            dst.extend_from_slice(src);
        }
    }
}

/// HumanML3D's IK rotations of joints 1..21 as `cont6d`. Per bone the reference computes
/// `rot_u_v = normalize([|v| + u·v, u × v])` (`qbetween(raw offset, bone)`) and the joint
/// quaternion `R⁻¹ · rot_u_v`, where R is the previous bone's `rot_u_v` (the root at a chain
/// start). `cont6d` of a quaternion is scale-free (`quat_to_matrix` divides by `|q|²`), so the
/// unnormalised product gives the same rotation without the two normalisations.
fn ik_block<const DIM: usize>(out: &mut [[f32; DIM]], global: &ClipSoa, work: &mut Work) {
    let rows = global.frames - 1;
    let Work {
        roots,
        root_runs,
        prev,
        cont6d,
        ..
    } = work;
    root_runs.set(&roots[..rows]);
    for c in cont6d.iter_mut() {
        c.resize(rows, 0.0);
    }
    for &(parent, child, chain_start) in &BONES {
        if chain_start {
            prev.copy_from(root_runs);
        }
        let rows = prev.w.len();
        let runs = |j: usize| -> Runs<'_> {
            (
                &global.run(0, j)[..rows],
                &global.run(1, j)[..rows],
                &global.run(2, j)[..rows],
            )
        };
        bone_cont6d(child, runs(parent), runs(child), prev, cont6d);
        // Rows are 263 apart: the strided stores come after the vectorised arithmetic.
        // (`min` is a no-op that bounds `start` for the compiler: no checks in the loop.)
        let start = (layout::ROT6D.start + 6 * (child - 1)).min(DIM - 6);
        let [c0, c1, c2, c3, c4, c5] = cont6d.each_ref().map(|c| &c[..out.len()]);
        for (t, dst) in out.iter_mut().enumerate() {
            let dst = &mut dst[start..start + 6];
            dst[0] = c0[t] as f32;
            dst[1] = c1[t] as f32;
            dst[2] = c2[t] as f32;
            dst[3] = c3[t] as f32;
            dst[4] = c4[t] as f32;
            dst[5] = c5[t] as f32;
        }
    }
}

/// The raw offset of `child` as `(axis, sign)` when it is a signed unit axis (all of
/// HumanML3D's raw offsets are).
fn rest_axis(child: usize) -> Option<(usize, f64)> {
    let u = RAW_OFFSETS[child];
    let axis = u.iter().position(|&c| c != 0.0)?;
    let others_zero = u.iter().enumerate().all(|(k, &c)| k == axis || c == 0.0);
    (others_zero && u[axis].abs() == 1.0).then_some((axis, f64::from(u[axis])))
}

/// `[|v| + u·v, u × v]` (unnormalised `qbetween(u, v)`) for `u = sign · e_A`: the products
/// with `u` are component picks, and component A of the axis is zero.
#[inline(always)]
fn axis_rot_u_v<const A: usize>(sign: f64, v: DVec3) -> DQuat {
    let len = v.length();
    match A {
        0 => DQuat::from_xyzw(0.0, -sign * v.z, sign * v.y, len + sign * v.x),
        1 => DQuat::from_xyzw(sign * v.z, 0.0, -sign * v.x, len + sign * v.y),
        _ => DQuat::from_xyzw(-sign * v.y, sign * v.x, 0.0, len + sign * v.z),
    }
}

/// `qmul(qinv(r), b)` for a `b` whose component A is zero: [`qmul`]'s sums in the same order
/// without the four products that are exactly zero.
#[inline(always)]
fn conj_mul_axis<const A: usize>(r: DQuat, b: DQuat) -> DQuat {
    let (w0, x0, y0, z0) = (r.w, -r.x, -r.y, -r.z);
    let (w1, x1, y1, z1) = (b.w, b.x, b.y, b.z);
    match A {
        0 => DQuat::from_xyzw(
            x0 * w1 + y0 * z1 - z0 * y1,
            w0 * y1 - x0 * z1 + y0 * w1,
            w0 * z1 + x0 * y1 + z0 * w1,
            w0 * w1 - y0 * y1 - z0 * z1,
        ),
        1 => DQuat::from_xyzw(
            w0 * x1 + x0 * w1 + y0 * z1,
            -(x0 * z1) + y0 * w1 + z0 * x1,
            w0 * z1 - y0 * x1 + z0 * w1,
            w0 * w1 - x0 * x1 - z0 * z1,
        ),
        _ => DQuat::from_xyzw(
            w0 * x1 + x0 * w1 - z0 * y1,
            w0 * y1 + y0 * w1 + z0 * x1,
            x0 * y1 - y0 * x1 + z0 * w1,
            w0 * w1 - x0 * x1 - y0 * y1,
        ),
    }
}

/// [`bone_cont6d_with`] for the bone ending at `child`, specialised to its rest axis.
fn bone_cont6d(
    child: usize,
    parent_runs: Runs<'_>,
    child_runs: Runs<'_>,
    prev: &mut QuatRuns,
    cont6d: &mut [Vec<f64>; 6],
) {
    let (p, c) = (parent_runs, child_runs);
    match rest_axis(child) {
        Some((0, s)) => bone_cont6d_with(
            |v| axis_rot_u_v::<0>(s, v),
            conj_mul_axis::<0>,
            p,
            c,
            prev,
            cont6d,
        ),
        Some((1, s)) => bone_cont6d_with(
            |v| axis_rot_u_v::<1>(s, v),
            conj_mul_axis::<1>,
            p,
            c,
            prev,
            cont6d,
        ),
        Some((_, s)) => bone_cont6d_with(
            |v| axis_rot_u_v::<2>(s, v),
            conj_mul_axis::<2>,
            p,
            c,
            prev,
            cont6d,
        ),
        None => {
            let u = DVec3::from_array(RAW_OFFSETS[child].map(f64::from));
            let rot_u_v = |v: DVec3| {
                let axis = u.cross(v);
                DQuat::from_xyzw(axis.x, axis.y, axis.z, v.length() + u.dot(v))
            };
            bone_cont6d_with(rot_u_v, |r, b| qmul(qinv(r), b), p, c, prev, cont6d)
        }
    }
}

/// Coordinate runs (x, y, z) of one joint over the rows.
type Runs<'a> = (&'a [f64], &'a [f64], &'a [f64]);

/// `cont6d(prev⁻¹ · rot_u_v)` of one bone for every frame of `prev`, into `cont6d` (one run
/// per component); `prev` becomes the bone's unnormalised `rot_u_v`.
#[inline(always)]
fn bone_cont6d_with(
    rot_u_v: impl Fn(DVec3) -> DQuat,
    conj_mul: impl Fn(DQuat, DQuat) -> DQuat,
    (px, py, pz): Runs<'_>,
    (cx, cy, cz): Runs<'_>,
    prev: &mut QuatRuns,
    cont6d: &mut [Vec<f64>; 6],
) {
    let rows = prev.w.len();
    let (px, py, pz) = (&px[..rows], &py[..rows], &pz[..rows]);
    let (cx, cy, cz) = (&cx[..rows], &cy[..rows], &cz[..rows]);
    let (pw, pqx, pqy, pqz) = (
        &mut prev.w[..rows],
        &mut prev.x[..rows],
        &mut prev.y[..rows],
        &mut prev.z[..rows],
    );
    let [c0, c1, c2, c3, c4, c5] = cont6d;
    let (c0, c1, c2) = (&mut c0[..rows], &mut c1[..rows], &mut c2[..rows]);
    let (c3, c4, c5) = (&mut c3[..rows], &mut c4[..rows], &mut c5[..rows]);
    for t in 0..rows {
        let v = DVec3::new(cx[t] - px[t], cy[t] - py[t], cz[t] - pz[t]);
        let b = rot_u_v(v);
        let r = DQuat::from_xyzw(pqx[t], pqy[t], pqz[t], pw[t]);
        let [a0, a1, a2, a3, a4, a5] = quat_to_cont6d(conj_mul(r, b));
        (c0[t], c1[t], c2[t], c3[t], c4[t], c5[t]) = (a0, a1, a2, a3, a4, a5);
        (pw[t], pqx[t], pqy[t], pqz[t]) = (b.w, b.x, b.y, b.z);
    }
}

/// First row (of `rows`) whose IK would be undefined: a bone of length zero or exactly
/// opposite to its rest direction (`qbetween` of opposite vectors is 0/0 in the reference).
/// Used where the IK block itself is not computed.
pub(super) fn first_degenerate_bone_row(scratch: &Scratch, rows: usize) -> Option<usize> {
    let global = &scratch.clip;
    let mut first: Option<usize> = None;
    for &(parent, child, _) in &BONES {
        let u = DVec3::from_array(RAW_OFFSETS[child].map(f64::from));
        let limit = first.unwrap_or(rows);
        let (p, c) = (
            [0, 1, 2].map(|k| &global.run(k, parent)[..limit]),
            [0, 1, 2].map(|k| &global.run(k, child)[..limit]),
        );
        let bone = |t: usize| DVec3::new(c[0][t] - p[0][t], c[1][t] - p[1][t], c[2][t] - p[2][t]);
        // Branch-free pass (vectorises): a bone along its rest axis, or not finite.
        let suspect = (0..limit).fold(false, |any, t| {
            let v = bone(t);
            any | (u.cross(v) == DVec3::ZERO) | !v.is_finite()
        });
        if !suspect {
            continue;
        }
        if let Some(t) = (0..limit).find(|&t| {
            let v = bone(t);
            u.cross(v) == DVec3::ZERO && v.length() + u.dot(v) == 0.0 || !v.is_finite()
        }) {
            first = Some(t);
        }
    }
    first
}
