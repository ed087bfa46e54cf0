//! [`RigidBody`]: the rigid-body mass properties `m`, `s`, `J` of a body
//! about a reference point, and its 6x6 mass matrix (docs/theory.md,
//! "Component invariants").
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Matrix6, Vector3};

use crate::frame::skew;

/// Rigid-body mass properties about a reference point `P` (axes of the
/// frame the vectors are in): mass `m`, kg; first moment
/// `s = sum m_j rho_j`, kg m; inertia `J = sum m_j (|rho_j|^2 I - rho_j rho_j^T)`
/// (plus the nodes' own rotary inertia), kg m^2, with `rho_j` the position
/// of mass `j` from `P`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    /// Mass `m`, kg.
    pub m: f64,
    /// First moment `s` about the reference point, kg m.
    pub s: Vector3<f64>,
    /// Inertia `J` about the reference point, kg m^2.
    pub J: Matrix3<f64>,
}

impl RigidBody {
    /// No mass.
    pub fn zero() -> RigidBody {
        RigidBody {
            m: 0.0,
            s: Vector3::zeros(),
            J: Matrix3::zeros(),
        }
    }

    /// A body of mass `m` (kg) with its centre of mass at `c` (m, from the
    /// reference point) and inertia `J_c` about its centre of mass (kg m^2):
    /// `s = m c`, `J = J_c + m (|c|^2 I - c c^T)` (parallel-axis rule).
    pub fn from_center_of_mass(m: f64, c: &Vector3<f64>, J_c: &Matrix3<f64>) -> RigidBody {
        RigidBody {
            m,
            s: m * c,
            J: J_c + parallel_axis(m, c),
        }
    }

    /// The same body about the point `d` (m) from the current reference
    /// point: `s' = s - m d`,
    /// `J' = J + m (|d|^2 I - d d^T) - 2 (s . d) I + s d^T + d s^T`.
    pub fn about(&self, d: &Vector3<f64>) -> RigidBody {
        let sd = self.s.dot(d);
        RigidBody {
            m: self.m,
            s: self.s - self.m * d,
            J: self.J + parallel_axis(self.m, d) - 2.0 * sd * Matrix3::identity()
                + self.s * d.transpose()
                + d * self.s.transpose(),
        }
    }

    /// The centre of mass from the reference point, `s / m`, m (`None`
    /// without mass).
    pub fn center_of_mass(&self) -> Option<Vector3<f64>> {
        (self.m > 0.0).then(|| self.s / self.m)
    }

    /// The 6x6 rigid mass matrix `[[m I, -s~], [s~, J]]` (rows and columns
    /// translation, then rotation), kg, kg m, kg m^2.
    pub fn matrix6(&self) -> Matrix6<f64> {
        let mut R = Matrix6::zeros();
        R.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(self.m * Matrix3::identity()));
        R.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&self.s)));
        R.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(&self.s));
        R.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.J);
        R
    }

    /// The body of a 6x6 rigid mass matrix `[[m I, -s~], [s~, J]]`
    /// (`m` from entry (0, 0), `s` from the lower-left block, `J` the
    /// lower-right block).
    pub fn from_matrix6(M: &Matrix6<f64>) -> RigidBody {
        let sk = M.fixed_view::<3, 3>(3, 0);
        RigidBody {
            m: M[(0, 0)],
            s: Vector3::new(sk[(2, 1)], sk[(0, 2)], sk[(1, 0)]),
            J: M.fixed_view::<3, 3>(3, 3).into_owned(),
        }
    }
}

impl std::ops::Add for RigidBody {
    type Output = RigidBody;
    /// Two bodies about the same reference point, combined.
    fn add(self, o: RigidBody) -> RigidBody {
        RigidBody {
            m: self.m + o.m,
            s: self.s + o.s,
            J: self.J + o.J,
        }
    }
}

impl std::ops::AddAssign for RigidBody {
    fn add_assign(&mut self, o: RigidBody) {
        *self = *self + o;
    }
}

/// `m (|c|^2 I - c c^T)`, kg m^2: the inertia of a point mass `m` at `c`.
pub fn parallel_axis(m: f64, c: &Vector3<f64>) -> Matrix3<f64> {
    m * (c.dot(c) * Matrix3::identity() - c * c.transpose())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Point masses `(m, position)` as a rigid body about `p`, summed directly.
    fn points_about(pts: &[(f64, Vector3<f64>)], p: &Vector3<f64>) -> RigidBody {
        pts.iter()
            .map(|(m, r)| RigidBody::from_center_of_mass(*m, &(r - p), &Matrix3::zeros()))
            .fold(RigidBody::zero(), |a, b| a + b)
    }

    #[test]
    fn about_equals_a_direct_sum_about_the_new_point() {
        let pts = [
            (2.0, Vector3::new(0.3, -1.2, 0.7)),
            (0.5, Vector3::new(-2.0, 0.4, 1.1)),
            (3.5, Vector3::new(1.5, 2.5, -0.9)),
        ];
        let p0 = Vector3::new(0.1, 0.2, -0.3);
        let p1 = Vector3::new(-1.4, 0.9, 2.2);
        let moved = points_about(&pts, &p0).about(&(p1 - p0));
        let direct = points_about(&pts, &p1);
        assert!((moved.m - direct.m).abs() < 1e-15);
        assert!((moved.s - direct.s).norm() < 1e-13);
        assert!((moved.J - direct.J).norm() < 1e-12);
    }

    #[test]
    fn matrix6_round_trips_and_gives_the_kinetic_energy() {
        let pts = [
            (1.0, Vector3::new(1.0, 0.0, 0.0)),
            (2.0, Vector3::new(0.0, -0.5, 0.25)),
        ];
        let b = points_about(&pts, &Vector3::zeros());
        assert_eq!(RigidBody::from_matrix6(&b.matrix6()), b);
        // 1/2 nu^T M nu = 1/2 sum m |v + w x r|^2
        let (v, w) = (Vector3::new(0.2, -0.1, 0.3), Vector3::new(0.05, 0.4, -0.2));
        let nu = nalgebra::Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
        let t = 0.5 * (nu.transpose() * b.matrix6() * nu)[(0, 0)];
        let direct: f64 = pts
            .iter()
            .map(|(m, r)| 0.5 * m * (v + w.cross(r)).norm_squared())
            .sum();
        assert!((t - direct).abs() < 1e-15);
        assert_eq!(b.center_of_mass().unwrap(), b.s / 3.0);
    }
}
