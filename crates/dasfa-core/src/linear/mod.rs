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
