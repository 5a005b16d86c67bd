//! The least-squares rotation between two sets of directions (the Kabsch / orthogonal Procrustes
//! problem): the `R` maximising `Σ wᵢ bᵢ·(R aᵢ)`, i.e. the rotation part of the polar
//! decomposition of `Σ wᵢ bᵢ aᵢᵀ`.
//!
//! Solved by the fixed-point iteration of Müller, Bender, Chentanez & Macklin, "A Robust Method
//! to Extract the Rotational Part of Deformations" (MIG 2016): rotate by
//! `ω = Σ wᵢ (R aᵢ) × bᵢ / |Σ wᵢ (R aᵢ)·bᵢ|` until `ω` vanishes. It needs no 3×3 SVD (glam has
//! none), always returns a proper rotation (never a reflection, which an SVD needs a determinant
//! fix for), and, started near the answer, converges in a few steps. It runs in f64 so that the
//! fit, not the arithmetic, sets the error.

use glam::{DQuat, DVec3, Quat, Vec3};

/// Iterations at most; started from a nearby frame the fit converges in well under ten.
const MAX_ITERATIONS: usize = 64;
/// Update angle (radians) below which the iteration has converged: far below a micrometre on a
/// one-metre bone.
const CONVERGED_RAD: f64 = 1e-12;

/// The rotation `R` that best turns the `rest` directions onto the `target` directions with
/// weights `weights` (`Σ wᵢ |R aᵢ − bᵢ|²` smallest when `aᵢ`, `bᵢ` are unit vectors), starting
/// the iteration at `start`. Unweighted pairs (weight 0 or zero vectors) are ignored; with fewer
/// than two independent directions the answer keeps the part of `start` they leave free.
pub fn kabsch_rotation(rest: &[Vec3], target: &[Vec3], weights: &[f32], start: Quat) -> Quat {
    let pairs: Vec<(DVec3, DVec3, f64)> = rest
        .iter()
        .zip(target)
        .zip(weights)
        .map(|((a, b), w)| (a.as_dvec3(), b.as_dvec3(), *w as f64))
        .filter(|(a, b, w)| *w > 0.0 && a.length_squared() > 0.0 && b.length_squared() > 0.0)
        .collect();
    let mut q = start.as_dquat().normalize();
    for _ in 0..MAX_ITERATIONS {
        let (mut torque, mut alignment) = (DVec3::ZERO, 0.0);
        for (a, b, w) in &pairs {
            let ra = q * *a;
            torque += *w * ra.cross(*b);
            alignment += *w * ra.dot(*b);
        }
        let omega = torque / (alignment.abs() + 1e-300);
        let angle = omega.length();
        if !angle.is_finite() || angle < CONVERGED_RAD {
            break;
        }
        q = (DQuat::from_axis_angle(omega / angle, angle) * q).normalize();
    }
    q.as_quat().normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_rotation_from_three_directions() {
        let truth = Quat::from_euler(glam::EulerRot::YXZ, 2.5, -0.7, 0.4);
        let rest = [
            Vec3::new(1.0, -0.3, 0.1).normalize(),
            Vec3::new(-1.0, -0.35, 0.0).normalize(),
            Vec3::Y,
        ];
        let target: Vec<Vec3> = rest.iter().map(|a| truth * *a).collect();
        // Even started far away (here 180° off about the vertical).
        for start in [Quat::IDENTITY, Quat::from_rotation_y(std::f32::consts::PI)] {
            let q = kabsch_rotation(&rest, &target, &[1.0; 3], start);
            assert!(q.dot(truth).abs() > 1.0 - 1e-6, "{q:?} vs {truth:?}");
        }
    }

    #[test]
    fn noisy_directions_give_the_least_squares_rotation() {
        // Two opposite perturbations of the same direction cancel: the best fit is the truth.
        let truth = Quat::from_rotation_x(0.3);
        let rest = [Vec3::X, Vec3::X, Vec3::Y];
        let d = Vec3::new(0.0, 0.0, 0.05);
        let target = [
            (truth * Vec3::X + d).normalize(),
            (truth * Vec3::X - d).normalize(),
            truth * Vec3::Y,
        ];
        let q = kabsch_rotation(&rest, &target, &[1.0; 3], Quat::IDENTITY);
        assert!(q.dot(truth).abs() > 1.0 - 1e-7);
    }
}
