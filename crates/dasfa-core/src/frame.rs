//! Rotations and skew matrices.
//!
//! Conventions (docs/theory.md section 1, docs/model-toml.md):
//! - `R_BA` maps components in frame A to components in frame B: `v_B = R_BA v_A`;
//!   its columns are A's axes written in B.
//! - Euler angles are intrinsic and listed in the order of their sequence:
//!   for `"ZYX"`, `R_BA = R_Z(a1) R_Y(a2) R_X(a3)`.
//! - Quaternions are `[w, x, y, z]`, scalar first, of the same rotation `R_BA`.
//! - `skew(x) y = x × y`.

use nalgebra::{Matrix3, Vector3};

/// Skew (cross-product) matrix `x~`, so that `skew(x) * y == x.cross(y)`.
pub fn skew(x: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -x.z, x.y, x.z, 0.0, -x.x, -x.y, x.x, 0.0)
}

/// Rotation by `angle` (rad) about the unit axis `axis` (Rodrigues):
/// `Rot = I + sin(a) h~ + (1 - cos(a)) h~^2`. A vector fixed in the rotated
/// frame has components `Rot * v` in the original one.
pub fn rotation_about(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let h = axis.normalize();
    let k = skew(&h);
    Matrix3::identity() + k * angle.sin() + k * k * (1.0 - angle.cos())
}

/// Elementary rotation about a body axis (0 = X, 1 = Y, 2 = Z) by `angle` rad.
pub fn elementary(axis: usize, angle: f64) -> Matrix3<f64> {
    let mut e = Vector3::zeros();
    e[axis] = 1.0;
    rotation_about(&e, angle)
}

/// `R_BA` from intrinsic Euler angles (rad) listed in the order of `sequence`
/// (three letters from X, Y, Z with no two equal neighbours, e.g. "ZYX", "ZXZ").
pub fn euler_intrinsic(sequence: &str, angles: [f64; 3]) -> Result<Matrix3<f64>, String> {
    let seq: Vec<char> = sequence.trim().to_ascii_uppercase().chars().collect();
    if seq.len() != 3 {
        return Err(format!(
            "sequence `{sequence}` must have three axes, e.g. \"ZYX\""
        ));
    }
    let mut axes = [0usize; 3];
    for (k, c) in seq.iter().enumerate() {
        axes[k] = match c {
            'X' => 0,
            'Y' => 1,
            'Z' => 2,
            _ => return Err(format!("sequence `{sequence}`: `{c}` is not X, Y or Z")),
        };
    }
    if axes[0] == axes[1] || axes[1] == axes[2] {
        return Err(format!(
            "sequence `{sequence}`: consecutive axes must differ"
        ));
    }
    Ok(elementary(axes[0], angles[0])
        * elementary(axes[1], angles[1])
        * elementary(axes[2], angles[2]))
}

/// `R_BA` from a quaternion `[w, x, y, z]` (normalised here; zero norm is an error).
pub fn quaternion_to_dcm(q: [f64; 4]) -> Result<Matrix3<f64>, String> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if !(n.is_finite() && n > 0.0) {
        return Err("quaternion has zero or non-finite norm".into());
    }
    if (n - 1.0).abs() > 1e-6 {
        return Err(format!("quaternion norm is {n:.9}, expected 1 (to 1e-6)"));
    }
    let (w, x, y, z) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    Ok(Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    ))
}

/// Check that `r` is a proper rotation: `r^T r = I` to `tol` and `det r = +1`.
pub fn check_rotation(r: &Matrix3<f64>, tol: f64) -> Result<(), String> {
    let e = (r.transpose() * r - Matrix3::identity()).abs().max();
    if e.is_nan() || e > tol {
        return Err(format!(
            "matrix is not orthonormal: max |R^T R - I| = {e:.3e} (tolerance {tol:.0e})"
        ));
    }
    let d = r.determinant();
    if d < 0.0 {
        return Err("matrix is a reflection (determinant -1), not a rotation".into());
    }
    Ok(())
}

/// Re-orthonormalise a nearly orthonormal matrix (polar decomposition by SVD),
/// so that round-off in a user's DCM does not leak into the physics.
pub fn orthonormalize(r: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = r.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => u * v_t,
        _ => *r,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skew_is_cross_product() {
        let a = Vector3::new(1.0, -2.0, 3.0);
        let b = Vector3::new(0.5, 4.0, -1.0);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
    }

    #[test]
    fn zyx_maps_x_axis_to_y_for_yaw_90() {
        let r = euler_intrinsic("ZYX", [90f64.to_radians(), 0.0, 0.0]).unwrap();
        let x_a_in_b = r * Vector3::x();
        assert!((x_a_in_b - Vector3::y()).norm() < 1e-15);
    }

    #[test]
    fn quaternion_matches_axis_angle() {
        let a = 0.7f64;
        let h = Vector3::new(1.0, 2.0, -2.0).normalize();
        let q = [
            (a / 2.0).cos(),
            h.x * (a / 2.0).sin(),
            h.y * (a / 2.0).sin(),
            h.z * (a / 2.0).sin(),
        ];
        let r1 = quaternion_to_dcm(q).unwrap();
        let r2 = rotation_about(&h, a);
        assert!((r1 - r2).abs().max() < 1e-15);
    }
}
