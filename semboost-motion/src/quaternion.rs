//! Quaternion and 6D rotation helpers with the semantics of the HumanML3D reference
//! (`common/quaternion.py`): quaternions are `[w, x, y, z]`, `qmul` is the Hamilton product,
//! `qrot(q, v) = v + 2·(w·(u×v) + u×(u×v))` with `u = (x, y, z)`, and
//! `qbetween(v0, v1) = normalize([|v0||v1| + v0·v1, v0×v1])`.
//!
//! Two 6D conventions exist and both are here: HumanML3D's `cont6d` (first two **columns** of
//! the rotation matrix, used in the 263 IK block) and SemanticBoost's / pytorch3d's 6D (first two
//! **rows**, used in the 269 rotation block; docs/design.md §Motion conventions).
//!
//! The same functions exist for `f32` ([`q32`], re-exported at this level) and `f64` ([`q64`],
//! used inside the feature pipeline so that float32 rounding does not accumulate). glam stores
//! quaternions as `(x, y, z, w)`; the `*_wxyz` helpers convert from and to the on-disk order.
//! The formulas are written out rather than delegated to glam so that non-unit inputs behave
//! exactly as in the reference.

macro_rules! quaternion_helpers {
    ($float:ident, $Quat:ident, $Vec3:ident, $Mat3:ident) => {
        use glam::{$Mat3, $Quat, $Vec3};

        /// `[w, x, y, z]` → quaternion.
        pub fn quat_from_wxyz(q: [$float; 4]) -> $Quat {
            $Quat::from_xyzw(q[1], q[2], q[3], q[0])
        }

        /// Quaternion → `[w, x, y, z]`.
        pub fn quat_to_wxyz(q: $Quat) -> [$float; 4] {
            [q.w, q.x, q.y, q.z]
        }

        /// Conjugate `[w, −x, −y, −z]` (the reference's `qinv`; the inverse for unit quaternions).
        pub fn qinv(q: $Quat) -> $Quat {
            $Quat::from_xyzw(-q.x, -q.y, -q.z, q.w)
        }

        /// Hamilton product `q · r`.
        pub fn qmul(q: $Quat, r: $Quat) -> $Quat {
            let (w0, x0, y0, z0) = (q.w, q.x, q.y, q.z);
            let (w1, x1, y1, z1) = (r.w, r.x, r.y, r.z);
            $Quat::from_xyzw(
                w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
                w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
                w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
                w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
            )
        }

        /// Rotates `v` by `q`: `v + 2·(w·(u×v) + u×(u×v))`.
        pub fn qrot(q: $Quat, v: $Vec3) -> $Vec3 {
            let u = $Vec3::new(q.x, q.y, q.z);
            let uv = u.cross(v);
            let uuv = u.cross(uv);
            v + 2.0 * (uv * q.w + uuv)
        }

        /// `q / |q|`.
        pub fn qnormalize(q: $Quat) -> $Quat {
            let n = (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z).sqrt();
            $Quat::from_xyzw(q.x / n, q.y / n, q.z / n, q.w / n)
        }

        /// The rotation taking direction `v0` to direction `v1` (always `w ≥ 0`; undefined,
        /// i.e. NaN, for exactly opposite vectors, as in the reference).
        pub fn qbetween(v0: $Vec3, v1: $Vec3) -> $Quat {
            let v = v0.cross(v1);
            let w = (v0.length_squared() * v1.length_squared()).sqrt() + v0.dot(v1);
            qnormalize($Quat::from_xyzw(v.x, v.y, v.z, w))
        }

        /// Rotation matrix of `q` (pytorch3d formula, valid for non-unit `q`).
        pub fn quat_to_matrix(q: $Quat) -> $Mat3 {
            let (r, i, j, k) = (q.w, q.x, q.y, q.z);
            let two_s = 2.0 / (r * r + i * i + j * j + k * k);
            // Rows of the matrix; glam is column-major, so build the transpose of the columns.
            $Mat3::from_cols(
                $Vec3::new(
                    1.0 - two_s * (j * j + k * k),
                    two_s * (i * j + k * r),
                    two_s * (i * k - j * r),
                ),
                $Vec3::new(
                    two_s * (i * j - k * r),
                    1.0 - two_s * (i * i + k * k),
                    two_s * (j * k + i * r),
                ),
                $Vec3::new(
                    two_s * (i * k + j * r),
                    two_s * (j * k - i * r),
                    1.0 - two_s * (i * i + j * j),
                ),
            )
        }

        /// HumanML3D `cont6d`: the first two **columns** of the rotation matrix, concatenated.
        pub fn quat_to_cont6d(q: $Quat) -> [$float; 6] {
            // The first two columns of `quat_to_matrix(q)`, without the third.
            let (r, i, j, k) = (q.w, q.x, q.y, q.z);
            let two_s = 2.0 / (r * r + i * i + j * j + k * k);
            [
                1.0 - two_s * (j * j + k * k),
                two_s * (i * j + k * r),
                two_s * (i * k - j * r),
                two_s * (i * j - k * r),
                1.0 - two_s * (i * i + k * k),
                two_s * (j * k + i * r),
            ]
        }

        /// First two columns of `m`, concatenated.
        pub fn matrix_to_cont6d(m: $Mat3) -> [$float; 6] {
            let (a, b) = (m.x_axis, m.y_axis);
            [a.x, a.y, a.z, b.x, b.y, b.z]
        }

        /// Inverse of [`matrix_to_cont6d`] (reference `cont6d_to_matrix`): `x = normalize(a)`,
        /// `z = normalize(x × b)`, `y = z × x`, columns `[x y z]`.
        pub fn cont6d_to_matrix(c: [$float; 6]) -> $Mat3 {
            let a = $Vec3::new(c[0], c[1], c[2]);
            let b = $Vec3::new(c[3], c[4], c[5]);
            let x = a / a.length();
            let z = x.cross(b);
            let z = z / z.length();
            let y = z.cross(x);
            $Mat3::from_cols(x, y, z)
        }

        /// SemanticBoost / pytorch3d 6D: the first two **rows** of the rotation matrix.
        pub fn matrix_to_rot6d(m: $Mat3) -> [$float; 6] {
            let t = m.transpose();
            matrix_to_cont6d(t)
        }

        /// Rows 6D of a quaternion's rotation matrix.
        pub fn quat_to_rot6d(q: $Quat) -> [$float; 6] {
            matrix_to_rot6d(quat_to_matrix(q))
        }

        /// Inverse of [`matrix_to_rot6d`] (pytorch3d `rotation_6d_to_matrix`, Gram–Schmidt on
        /// the rows): `b1 = normalize(a1)`, `b2 = normalize(a2 − (b1·a2) b1)`, `b3 = b1 × b2`.
        pub fn rot6d_to_matrix(d: [$float; 6]) -> $Mat3 {
            let a1 = $Vec3::new(d[0], d[1], d[2]);
            let a2 = $Vec3::new(d[3], d[4], d[5]);
            let b1 = a1 / a1.length();
            let b2 = a2 - b1.dot(a2) * b1;
            let b2 = b2 / b2.length();
            let b3 = b1.cross(b2);
            $Mat3::from_cols(b1, b2, b3).transpose()
        }

        /// Unit quaternion of a rotation matrix (`w ≥ 0`).
        pub fn matrix_to_quat(m: $Mat3) -> $Quat {
            let q = $Quat::from_mat3(&m).normalize();
            if q.w < 0.0 {
                -q
            } else {
                q
            }
        }

        /// Removes sign flips between consecutive frames, per joint (reference `qfix`): frame t
        /// is negated when the number of negative dot products between consecutive frames up to
        /// t is odd.
        pub fn qfix<const J: usize>(frames: &[[$Quat; J]]) -> Vec<[$Quat; J]> {
            let flat: Vec<$Quat> = frames.iter().flatten().copied().collect();
            qfix_flat(&flat, J)
                .chunks_exact(J.max(1))
                .map(|c| std::array::from_fn(|j| c[j]))
                .collect()
        }

        /// [`qfix`] on T·`joints` quaternions stored frame by frame (any joint count).
        pub fn qfix_flat(quats: &[$Quat], joints: usize) -> Vec<$Quat> {
            let mut out = quats.to_vec();
            if joints == 0 {
                return out;
            }
            let mut flips = vec![false; joints];
            for t in 1..quats.len() / joints {
                for j in 0..joints {
                    let (cur, prev) = (quats[t * joints + j], quats[(t - 1) * joints + j]);
                    if cur.dot(prev) < 0.0 {
                        flips[j] = !flips[j];
                    }
                    if flips[j] {
                        out[t * joints + j] = -cur;
                    }
                }
            }
            out
        }
    };
}

/// `f64` helpers on [`glam::DQuat`] / [`glam::DVec3`] / [`glam::DMat3`].
pub mod q64 {
    quaternion_helpers!(f64, DQuat, DVec3, DMat3);
}

/// `f32` helpers on [`glam::Quat`] / [`glam::Vec3`] / [`glam::Mat3`]. Each computes in `f64`
/// and rounds once, which keeps results within half an ulp of exact (the reference's float32
/// torch results differ from exact by a few ulps, in an order we cannot reproduce bit for bit).
pub mod q32 {
    use super::q64;
    use glam::{Mat3, Quat, Vec3};

    pub fn quat_from_wxyz(q: [f32; 4]) -> Quat {
        Quat::from_xyzw(q[1], q[2], q[3], q[0])
    }
    pub fn quat_to_wxyz(q: Quat) -> [f32; 4] {
        [q.w, q.x, q.y, q.z]
    }
    /// See [`q64::qinv`].
    pub fn qinv(q: Quat) -> Quat {
        Quat::from_xyzw(-q.x, -q.y, -q.z, q.w)
    }
    /// See [`q64::qmul`].
    pub fn qmul(q: Quat, r: Quat) -> Quat {
        q64::qmul(q.as_dquat(), r.as_dquat()).as_quat()
    }
    /// See [`q64::qrot`].
    pub fn qrot(q: Quat, v: Vec3) -> Vec3 {
        q64::qrot(q.as_dquat(), v.as_dvec3()).as_vec3()
    }
    /// See [`q64::qnormalize`].
    pub fn qnormalize(q: Quat) -> Quat {
        q64::qnormalize(q.as_dquat()).as_quat()
    }
    /// See [`q64::qbetween`].
    pub fn qbetween(v0: Vec3, v1: Vec3) -> Quat {
        q64::qbetween(v0.as_dvec3(), v1.as_dvec3()).as_quat()
    }
    /// See [`q64::quat_to_matrix`].
    pub fn quat_to_matrix(q: Quat) -> Mat3 {
        q64::quat_to_matrix(q.as_dquat()).as_mat3()
    }
    /// See [`q64::quat_to_cont6d`].
    pub fn quat_to_cont6d(q: Quat) -> [f32; 6] {
        q64::quat_to_cont6d(q.as_dquat()).map(|v| v as f32)
    }
    /// See [`q64::matrix_to_cont6d`].
    pub fn matrix_to_cont6d(m: Mat3) -> [f32; 6] {
        q64::matrix_to_cont6d(m.as_dmat3()).map(|v| v as f32)
    }
    /// See [`q64::cont6d_to_matrix`].
    pub fn cont6d_to_matrix(c: [f32; 6]) -> Mat3 {
        q64::cont6d_to_matrix(c.map(f64::from)).as_mat3()
    }
    /// See [`q64::matrix_to_rot6d`].
    pub fn matrix_to_rot6d(m: Mat3) -> [f32; 6] {
        q64::matrix_to_rot6d(m.as_dmat3()).map(|v| v as f32)
    }
    /// See [`q64::quat_to_rot6d`].
    pub fn quat_to_rot6d(q: Quat) -> [f32; 6] {
        q64::quat_to_rot6d(q.as_dquat()).map(|v| v as f32)
    }
    /// See [`q64::rot6d_to_matrix`].
    pub fn rot6d_to_matrix(d: [f32; 6]) -> Mat3 {
        q64::rot6d_to_matrix(d.map(f64::from)).as_mat3()
    }
    /// See [`q64::matrix_to_quat`].
    pub fn matrix_to_quat(m: Mat3) -> Quat {
        q64::matrix_to_quat(m.as_dmat3()).as_quat()
    }
    /// See [`q64::qfix_flat`].
    pub fn qfix_flat(quats: &[Quat], joints: usize) -> Vec<Quat> {
        let wide: Vec<glam::DQuat> = quats.iter().map(|q| q.as_dquat()).collect();
        q64::qfix_flat(&wide, joints)
            .iter()
            .map(|q| q.as_quat())
            .collect()
    }
    /// See [`q64::qfix`].
    pub fn qfix<const J: usize>(frames: &[[Quat; J]]) -> Vec<[Quat; J]> {
        let wide: Vec<[glam::DQuat; J]> = frames.iter().map(|f| f.map(|q| q.as_dquat())).collect();
        q64::qfix(&wide)
            .iter()
            .map(|f| f.map(|q| q.as_quat()))
            .collect()
    }
}

pub use q32::*;

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    fn close(a: &[f32], b: &[f32], tol: f32) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < tol)
    }

    #[test]
    fn qrot_matches_glam_for_unit_quaternions() {
        let q = Quat::from_euler(glam::EulerRot::YXZ, 0.4, -1.1, 0.3);
        let v = Vec3::new(0.3, -2.0, 1.5);
        assert!(close(&qrot(q, v).to_array(), &(q * v).to_array(), 1e-5));
        assert!(close(&quat_to_wxyz(qmul(q, q)), &quat_to_wxyz(q * q), 1e-6));
    }

    #[test]
    fn matrix_and_6d_conventions_round_trip() {
        let q = Quat::from_euler(glam::EulerRot::XYZ, 0.7, 0.2, -1.3);
        let m = quat_to_matrix(q);
        assert!(close(
            &m.to_cols_array(),
            &glam::Mat3::from_quat(q).to_cols_array(),
            1e-6
        ));
        assert!(close(
            &cont6d_to_matrix(quat_to_cont6d(q)).to_cols_array(),
            &m.to_cols_array(),
            1e-6
        ));
        assert!(close(
            &rot6d_to_matrix(quat_to_rot6d(q)).to_cols_array(),
            &m.to_cols_array(),
            1e-6
        ));
        let back = matrix_to_quat(m);
        assert!(back.dot(q).abs() > 1.0 - 1e-6);
    }

    #[test]
    fn rows_6d_is_first_two_rows() {
        let m = quat_to_matrix(Quat::from_rotation_z(0.5));
        let d = matrix_to_rot6d(m);
        assert!(close(&d[..3], &m.row(0).to_array(), 1e-7));
        assert!(close(&d[3..], &m.row(1).to_array(), 1e-7));
    }

    #[test]
    fn qfix_negates_after_a_flip() {
        let q = Quat::from_rotation_y(0.1);
        let frames = [[q, q], [-q, q], [-q, -q]];
        let fixed = qfix(&frames);
        assert!(fixed.iter().flatten().all(|x| x.dot(q) > 0.0));
        let flat: Vec<Quat> = frames.iter().flatten().copied().collect();
        assert_eq!(qfix_flat(&flat, 2), fixed.concat());
    }

    #[test]
    fn qbetween_maps_v0_onto_v1() {
        let (a, b) = (Vec3::new(1.0, 2.0, 0.5), Vec3::new(-0.3, 0.1, 2.0));
        let q = qbetween(a, b);
        assert!(q.w >= 0.0);
        assert!(close(
            &qrot(q, a.normalize()).to_array(),
            &b.normalize().to_array(),
            1e-6
        ));
    }
}
