//! Where the body frame meets the world frame: one typed rotation instead
//! of row-major arrays multiplied by hand.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// The rotation taking body-frame vectors (x nose, y port, z up) to the
/// world frame (x east, y north, z up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyToWorld(pub Rotation3<f64>);

impl BodyToWorld {
    /// From MuJoCo's body or site orientation matrix (`xmat`, body -> world).
    pub fn from_matrix(m: Matrix3<f64>) -> Self {
        Self(Rotation3::from_matrix_unchecked(m))
    }

    /// From a MuJoCo quaternion (w, x, y, z), normalised here. Written out
    /// (not `UnitQuaternion`) so its rounding matches the matrices the
    /// measured results were produced with, bit for bit.
    pub fn from_quat_wxyz(q: [f64; 4]) -> Self {
        let [w, x, y, z] = q;
        let n = (w * w + x * x + y * y + z * z).sqrt();
        let (w, x, y, z) = (w / n, x / n, y / n, z / n);
        Self::from_matrix(Matrix3::new(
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

    /// A body-frame vector in world axes.
    pub fn to_world(&self, v_body: [f64; 3]) -> [f64; 3] {
        (self.0 * Vector3::from(v_body)).into()
    }

    /// A world-frame vector in body axes.
    pub fn to_body(&self, v_world: [f64; 3]) -> [f64; 3] {
        (self.0.inverse() * Vector3::from(v_world)).into()
    }

    /// A tensor diagonal in the body frame, in world axes: R diag(d) R^T.
    pub fn diagonal_in_world(&self, d_body: [f64; 3]) -> Matrix3<f64> {
        let r = self.0.matrix();
        r * Matrix3::from_diagonal(&Vector3::from(d_body)) * r.transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quarter_turn_about_z_maps_the_nose_to_north() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let r = BodyToWorld::from_quat_wxyz([h, 0.0, 0.0, h]);
        let nose = r.to_world([1.0, 0.0, 0.0]);
        assert!(nose[0].abs() < 1e-12 && (nose[1] - 1.0).abs() < 1e-12, "{nose:?}");
        let back = r.to_body([0.0, 1.0, 0.0]);
        assert!((back[0] - 1.0).abs() < 1e-12 && back[1].abs() < 1e-12, "{back:?}");
        // MuJoCo's row-major xmat of the same rotation gives the same map.
        let m = Matrix3::from_row_slice(&[0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(BodyToWorld::from_matrix(m).to_world([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]);
        // The body's (1, 2, 3) diagonal seen from the world swaps x and y.
        let t = r.diagonal_in_world([1.0, 2.0, 3.0]);
        assert!((t[(0, 0)] - 2.0).abs() < 1e-12 && (t[(1, 1)] - 1.0).abs() < 1e-12 && (t[(2, 2)] - 3.0).abs() < 1e-12);
        assert!(t[(0, 1)].abs() < 1e-12);
    }
}
