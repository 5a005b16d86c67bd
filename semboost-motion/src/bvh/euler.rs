//! Euler angles of BVH rotation channels: `CHANNELS … Zrotation Xrotation Yrotation` means
//! `R = Rz(z)·Rx(x)·Ry(y)` (channels compose left to right), angles in degrees.

use glam::{DMat3, Quat};

use super::Channel;

/// Rotation of `channels` (rotation channels only are used) with `values` in degrees.
pub fn euler_to_quat(channels: &[Channel], values: &[f32]) -> Quat {
    let mut q = Quat::IDENTITY;
    for (c, &v) in channels.iter().zip(values) {
        if c.is_rotation() {
            q *= Quat::from_axis_angle(c.axis(), v.to_radians());
        }
    }
    q.normalize()
}

/// `(z, x, y)` in degrees with `q = Rz(z)·Rx(x)·Ry(y)`.
///
/// Computed in f64 with `x` from `atan2` (well conditioned at every angle): near `x = ±90°` the
/// `z` and `y` of an f32 decomposition lose enough precision to move a shin's end by millimetres.
pub fn quat_to_euler_zxy(q: Quat) -> [f32; 3] {
    let m = DMat3::from_quat(q.as_dquat().normalize());
    // Row r, column c of the matrix is `m.col(c)[r]`.
    let r = |row: usize, col: usize| m.col(col)[row];
    let cos_x = (r(0, 1) * r(0, 1) + r(1, 1) * r(1, 1)).sqrt();
    let x = r(2, 1).atan2(cos_x);
    let (z, y) = if cos_x > 1e-9 {
        ((-r(0, 1)).atan2(r(1, 1)), (-r(2, 0)).atan2(r(2, 2)))
    } else {
        // Gimbal lock: only z ± y is defined; put it all in z.
        (r(1, 0).atan2(r(0, 0)), 0.0)
    };
    [
        z.to_degrees() as f32,
        x.to_degrees() as f32,
        y.to_degrees() as f32,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    const ZXY: [Channel; 3] = [Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];

    #[test]
    fn zxy_round_trips() {
        for &(a, b, c) in &[
            (10.0, 20.0, 30.0),
            (-170.0, 80.0, 5.0),
            (95.0, -45.0, -120.0),
        ] {
            let q = euler_to_quat(&ZXY, &[a, b, c]);
            let e = quat_to_euler_zxy(q);
            let back = euler_to_quat(&ZXY, &e);
            assert!(q.dot(back).abs() > 1.0 - 1e-6, "{e:?}");
        }
    }

    #[test]
    fn channels_compose_left_to_right() {
        let q = euler_to_quat(&ZXY, &[90.0, 90.0, 0.0]);
        let expected = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2)
            * Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
        assert!((q * Vec3::Y - expected * Vec3::Y).length() < 1e-5);
    }

    #[test]
    fn gimbal_lock_still_reproduces_the_rotation() {
        let q = euler_to_quat(&ZXY, &[30.0, 90.0, 40.0]);
        let back = euler_to_quat(&ZXY, &quat_to_euler_zxy(q));
        assert!(q.dot(back).abs() > 1.0 - 1e-5);
    }
}
