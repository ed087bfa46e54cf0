//! Linear models for control design (docs/theory.md section 5).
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
/// (docs/theory.md section 5): `M qddot + D qdot + K q = B_u u`,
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

mod bode;
mod channels;
mod config;
mod node;

/// linear.json is written (and read) with the other outputs, in [`crate::io::linear_json`].
pub use crate::io::linear_json::linear_json;
/// The MAT-file writer lives with the other outputs in [`crate::io::mat`].
pub use crate::io::mat::{write_mat, write_state_space_mat, MatValue};
pub use bode::{frequency_response, log_grid, FrequencyResponse};
pub use channels::{
    input_channels, output_channels, InputChannel, InputKind, InputSpec, Level, OutputChannel,
    OutputKind, OutputSpec,
};
pub use config::{apply_channel_key, LinearConfig};
pub use node::{NodeKind, NodeRef};

use crate::assembly::SystemModel;
use crate::error::{Error, Result};
use crate::model::{HingeKind, Spacecraft};

/// What to do with the translation of `O` (docs/theory.md section 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Translation {
    /// Keep `x` (3 coordinates, no stiffness) in the model.
    Keep,
    /// Eliminate it with the linear momentum: `v = m^-1 (p - F_t etadot)`.
    /// Translational node outputs are then relative to a non-rotating frame
    /// moving with the centre of mass.
    #[default]
    Eliminate,
}

impl Translation {
    /// Parse `keep` / `eliminate`.
    pub fn parse(s: &str) -> Result<Translation> {
        match s {
            "keep" => Ok(Translation::Keep),
            "eliminate" => Ok(Translation::Eliminate),
            _ => Err(Error::invalid(
                "translation",
                format!("`{s}`: expected \"keep\" or \"eliminate\""),
            )),
        }
    }
}

/// Which inputs and outputs a linear model has, and what it does with translation.
#[derive(Debug, Clone, Default)]
pub struct LinearOptions {
    /// Input groups.
    pub inputs: Vec<InputSpec>,
    /// Output groups.
    pub outputs: Vec<OutputSpec>,
    /// Keep or eliminate the translation of `O`.
    pub translation: Translation,
}

impl SecondOrderModel {
    /// Build the second-order model of the assembled `model` (its hinge
    /// angles; rest, `omega = 0`): `q = [phi, x (kept), theta (spring-less
    /// free hinges), theta (free hinges with a spring), eta]`; `n_rigid` counts
    /// up to the spring-less hinges.
    /// Driven and fixed hinges are locked (a driven hinge's motion is imposed,
    /// so its perturbation is zero).
    pub fn from_system(
        sc: &Spacecraft,
        model: &SystemModel,
        opts: &LinearOptions,
    ) -> Result<SecondOrderModel> {
        let keep = opts.translation == Translation::Keep;
        let ins = input_channels(sc, model, &opts.inputs)?;
        let outs = output_channels(sc, model, &opts.outputs, keep)?;
        let lay = &model.layout;
        let n = lay.n;
        // q order, as nu indices
        let mut sel: Vec<usize> = vec![3, 4, 5];
        let mut names: Vec<String> = vec!["phi_x".into(), "phi_y".into(), "phi_z".into()];
        if keep {
            sel.extend([0, 1, 2]);
            names.extend(["x_x".to_string(), "x_y".into(), "x_z".into()]);
        }
        // Free hinges: spring-less ones are rigid-body coordinates (counted in
        // n_rigid); a hinge with a spring is an elastic coordinate and follows.
        let free: Vec<usize> = sc
            .appendages
            .iter()
            .zip(&lay.hinge)
            .filter_map(|(a, h)| match (a.hinge.kind, h) {
                (HingeKind::Free, Some(h)) => Some(*h),
                _ => None,
            })
            .collect();
        let sprung = |h: usize| model.stiffness_matrix[(h, h)] != 0.0;
        for &h in free.iter().filter(|&&h| !sprung(h)) {
            sel.push(h);
            names.push(model.dof_names[h].clone());
        }
        let n_rigid = sel.len();
        for &h in free.iter().filter(|&&h| sprung(h)) {
            sel.push(h);
            names.push(model.dof_names[h].clone());
        }
        for d in lay
            .body
            .clone()
            .chain(lay.appendages.iter().flat_map(|r| r.clone()))
        {
            sel.push(d);
            names.push(model.dof_names[d].clone());
        }
        let ns = sel.len();
        let Mf = &model.mass_matrix;
        let pick = |A: &DMatrix<f64>| DMatrix::from_fn(ns, ns, |i, j| A[(sel[i], sel[j])]);
        let mut M = pick(Mf);
        let K = pick(&model.stiffness_matrix);
        let D = pick(&model.damping_matrix);
        let Bn = DMatrix::from_fn(n, ins.len(), |i, j| ins[j].column[i]);
        let mut B_u = DMatrix::from_fn(ns, ins.len(), |i, j| Bn[(sel[i], j)]);
        let p = outs.len();
        let row_of = |lev: Level| {
            DMatrix::from_fn(p, n, |i, j| {
                if outs[i].level == lev {
                    outs[i].row[j]
                } else {
                    0.0
                }
            })
        };
        let Cn = [
            row_of(Level::Displacement),
            row_of(Level::Velocity),
            row_of(Level::Acceleration),
        ];
        let mut Cs: Vec<DMatrix<f64>> = Cn
            .iter()
            .map(|C| DMatrix::from_fn(p, ns, |i, j| C[(i, sel[j])]))
            .collect();
        if !keep {
            // v = -Mvv^-1 Mvs nu_s (+ momentum): X = Mvv^-1 Mvs
            let Mvv = Mf.view((0, 0), (3, 3)).into_owned();
            let Mvs = DMatrix::from_fn(3, ns, |i, j| Mf[(i, sel[j])]);
            let Mvv_inv = Mvv.try_inverse().ok_or_else(|| {
                Error::numerical("linear model", "translational mass block is singular")
            })?;
            let X = &Mvv_inv * &Mvs;
            M -= Mvs.transpose() * &X;
            M = (&M + M.transpose()) * 0.5;
            let Bv = Bn.rows(0, 3).into_owned();
            B_u -= X.transpose() * Bv;
            for (C, Cfull) in Cs.iter_mut().zip(&Cn) {
                let Cv = Cfull.columns(0, 3).into_owned();
                *C -= Cv * &X;
            }
        }
        let [C_q, C_v, C_a]: [DMatrix<f64>; 3] = Cs
            .try_into()
            .map_err(|_| Error::numerical("linear model", "internal"))?;
        Ok(SecondOrderModel {
            M,
            D,
            K,
            B_u,
            C_q,
            C_v,
            C_a,
            dof_names: names,
            input_names: ins.iter().map(|c| c.name.clone()).collect(),
            output_names: outs.iter().map(|c| c.name.clone()).collect(),
            n_rigid,
        })
    }

    /// Number of coordinates `q`.
    pub fn n_dof(&self) -> usize {
        self.M.nrows()
    }

    /// Natural frequencies of `(K, M)`, Hz, ascending (zeros for rigid-body coordinates).
    pub fn frequencies_hz(&self) -> Result<Vec<f64>> {
        let e = crate::linalg::generalized_eigen(&self.K, &self.M, "linear model frequencies")?;
        Ok(e.eigenvalues
            .iter()
            .map(|l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
            .collect())
    }

    /// The state-space form, `x = [q; qdot]`:
    /// `A = [0 I; -M^-1 K  -M^-1 D]`, `B = [0; M^-1 B_u]`,
    /// `C = [C_q - C_a M^-1 K,  C_v - C_a M^-1 D]`, `D = C_a M^-1 B_u`.
    pub fn to_state_space(&self) -> Result<StateSpace> {
        let n = self.n_dof();
        let m = self.B_u.ncols();
        let chol = self.M.clone().cholesky().ok_or_else(|| {
            Error::numerical("state-space model", "mass matrix is not positive definite")
        })?;
        let MiK = chol.solve(&self.K);
        let MiD = chol.solve(&self.D);
        let MiB = chol.solve(&self.B_u);
        let mut A = DMatrix::zeros(2 * n, 2 * n);
        A.view_mut((0, n), (n, n))
            .copy_from(&DMatrix::identity(n, n));
        A.view_mut((n, 0), (n, n)).copy_from(&(-&MiK));
        A.view_mut((n, n), (n, n)).copy_from(&(-&MiD));
        let mut B = DMatrix::zeros(2 * n, m);
        B.view_mut((n, 0), (n, m)).copy_from(&MiB);
        let p = self.C_q.nrows();
        let mut C = DMatrix::zeros(p, 2 * n);
        C.view_mut((0, 0), (p, n))
            .copy_from(&(&self.C_q - &self.C_a * &MiK));
        C.view_mut((0, n), (p, n))
            .copy_from(&(&self.C_v - &self.C_a * &MiD));
        let D = &self.C_a * &MiB;
        let mut state_names: Vec<String> =
            self.dof_names.iter().map(|s| format!("q:{s}")).collect();
        state_names.extend(self.dof_names.iter().map(|s| format!("qdot:{s}")));
        Ok(StateSpace {
            A,
            B,
            C,
            D,
            input_names: self.input_names.clone(),
            output_names: self.output_names.clone(),
            state_names,
        })
    }
}
