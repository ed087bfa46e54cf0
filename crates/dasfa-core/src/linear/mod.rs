//! Linear models for control design (THEORY.md section 5).
//!
//! [`StateSpace`] is the common currency of the linear-model, reduction and
//! export code: `xdot = A x + B u`, `y = C x + D u`, with named channels.
#![allow(non_snake_case)]

use nalgebra::DMatrix;

/// A continuous-time state-space model with named inputs, outputs and states.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// State matrix `A` (n x n), 1/s.
    pub A: DMatrix<f64>,
    /// Input matrix `B` (n x m).
    pub B: DMatrix<f64>,
    /// Output matrix `C` (p x n).
    pub C: DMatrix<f64>,
    /// Feedthrough `D` (p x m).
    pub D: DMatrix<f64>,
    /// Input names, one per column of `B` (e.g. `torque_x`, `hinge_torque_array_py`).
    pub input_names: Vec<String>,
    /// Output names, one per row of `C` (e.g. `attitude_x`, `rate_y`).
    pub output_names: Vec<String>,
    /// State names, one per row of `A` (e.g. `q:eta_array_py_1`, `qdot:omega_x`).
    pub state_names: Vec<String>,
}

impl StateSpace {
    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.A.nrows()
    }

    /// Number of inputs.
    pub fn n_inputs(&self) -> usize {
        self.B.ncols()
    }

    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.C.nrows()
    }
}

/// The second-order linear model about rest at fixed hinge angles
/// (THEORY.md section 5): `M qddot + D qdot + K q = B_u u`,
/// `y = C_q q + C_v qdot + C_a qddot`.
///
/// `q` is `[phi (small attitude rotation vector, rad), x (translation of O, m, when kept),
/// theta (free hinges), eta (modal coordinates)]` in the order of `dof_names`.
/// The linear-model builder produces it for chosen inputs and outputs; the
/// reduction module works on it (modal form) and on [`StateSpace`].
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrderModel {
    /// Mass matrix `M` (n x n).
    pub M: DMatrix<f64>,
    /// Damping matrix `D` (n x n).
    pub D: DMatrix<f64>,
    /// Stiffness matrix `K` (n x n).
    pub K: DMatrix<f64>,
    /// Input map `B_u` (n x m).
    pub B_u: DMatrix<f64>,
    /// Output map on displacements `C_q` (p x n).
    pub C_q: DMatrix<f64>,
    /// Output map on velocities `C_v` (p x n).
    pub C_v: DMatrix<f64>,
    /// Output map on accelerations `C_a` (p x n).
    pub C_a: DMatrix<f64>,
    /// Coordinate names, one per row of `M`.
    pub dof_names: Vec<String>,
    /// Input names, one per column of `B_u`.
    pub input_names: Vec<String>,
    /// Output names, one per row of `C_q`.
    pub output_names: Vec<String>,
    /// Number of leading rigid-body coordinates (no stiffness): attitude,
    /// translation if kept, and spring-less free hinges. Always kept by reduction.
    pub n_rigid: usize,
}
