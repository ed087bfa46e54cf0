//! System modes of the assembled model (docs/theory.md section 5).
#![allow(non_snake_case)]

use nalgebra::DMatrix;

use super::SystemModel;
use crate::error::Result;
use crate::linalg::generalized_eigen;
use crate::model::HingeKind;

/// Free-free ("unconstrained") modes of the spacecraft.
#[derive(Debug, Clone)]
pub struct SystemModes {
    /// Frequencies, Hz, ascending; rigid-body modes (`|lambda| <= 1e-10
    /// lambda_max`) are exactly 0, and a negative eigenvalue beyond that would
    /// show as a negative frequency.
    pub frequencies_hz: Vec<f64>,
    /// Number of rigid-body (zero-frequency) modes: 6 for a free spacecraft,
    /// plus one per free hinge without a spring.
    pub n_rigid: usize,
    /// Mode shapes, columns, mass-normalised, in the DOFs `dofs`.
    pub shapes: DMatrix<f64>,
    /// Indices (into the model's `nu`) of the DOFs the modes are expressed in
    /// (driven hinges are held and left out).
    pub dofs: Vec<usize>,
    /// Modes with the core held fixed (launcher-interface style), with
    /// effective masses.
    pub constrained: ConstrainedModes,
}

/// Modes of the flexible coordinates with `v = omega = 0` (core fixed), and
/// their modal effective masses with respect to the core's six DOFs.
#[derive(Debug, Clone)]
pub struct ConstrainedModes {
    /// Frequencies, Hz.
    pub frequencies_hz: Vec<f64>,
    /// Participation factors `Gamma = X^T M_fr` (n x 6).
    pub participation: DMatrix<f64>,
    /// Effective mass per mode and axis (`Gamma^2`), kg and kg m^2 (n x 6).
    pub effective_mass: DMatrix<f64>,
    /// Effective mass fraction per mode and axis (`Gamma^2 / M_rr,aa`).
    pub effective_mass_fraction: DMatrix<f64>,
    /// The rigid mass per axis `M_rr,aa` the fractions are of: total mass,
    /// kg (x, y, z), and the whole spacecraft's moments of inertia about
    /// `O`, kg m^2 (x, y, z in B).
    pub rigid_mass: [f64; 6],
}

impl ConstrainedModes {
    /// Cumulative effective mass fraction (n x 6): row `k` is the sum of the
    /// fractions of modes `0..=k` (ascending frequency) on each axis. With
    /// all the modes of complete components the last row is the share of
    /// the rigid mass not held by the core (docs/theory.md section 7, item 1).
    pub fn cumulative_fraction(&self) -> DMatrix<f64> {
        let f = &self.effective_mass_fraction;
        let mut c = f.clone();
        for k in 1..c.nrows() {
            for a in 0..c.ncols() {
                c[(k, a)] += c[(k - 1, a)];
            }
        }
        c
    }
}

/// Solve the free-free and core-fixed eigenproblems of `model`.
pub fn system_modes(model: &SystemModel, hinge_kinds: &[HingeKind]) -> Result<SystemModes> {
    let n = model.layout.n;
    let mut held = vec![false; n];
    for (i, h) in model.layout.hinge.iter().enumerate() {
        if let (Some(d), Some(HingeKind::Driven)) = (h, hinge_kinds.get(i)) {
            held[*d] = true;
        }
    }
    let dofs: Vec<usize> = (0..n).filter(|d| !held[*d]).collect();
    let sub = |A: &DMatrix<f64>, r: &[usize], c: &[usize]| {
        DMatrix::from_fn(r.len(), c.len(), |i, j| A[(r[i], c[j])])
    };
    let M = sub(&model.mass_matrix, &dofs, &dofs);
    let K = sub(&model.stiffness_matrix, &dofs, &dofs);
    let e = generalized_eigen(&K, &M, "system modes")?;
    let lmax = e.eigenvalues.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let tol = 1e-10 * lmax.max(1.0);
    let n_rigid = e.eigenvalues.iter().filter(|l| l.abs() <= tol).count();
    // rigid-body modes are reported as exactly 0 Hz
    let frequencies_hz = e
        .eigenvalues
        .iter()
        .map(|l| {
            if l.abs() <= tol {
                0.0
            } else {
                l.signum() * l.abs().sqrt() / (2.0 * std::f64::consts::PI)
            }
        })
        .collect();

    // Core-fixed modes.
    let rigid: Vec<usize> = (0..6).collect();
    let flex: Vec<usize> = dofs.iter().copied().filter(|d| *d >= 6).collect();
    let Mff = sub(&model.mass_matrix, &flex, &flex);
    let Kff = sub(&model.stiffness_matrix, &flex, &flex);
    let Mfr = sub(&model.mass_matrix, &flex, &rigid);
    let Mrr = sub(&model.mass_matrix, &rigid, &rigid);
    let c = generalized_eigen(&Kff, &Mff, "core-fixed modes")?;
    let G = c.vectors.transpose() * &Mfr;
    let eff = G.map(|x| x * x);
    let frac = DMatrix::from_fn(eff.nrows(), 6, |k, a| {
        let full = Mrr[(a, a)];
        if full > 0.0 {
            eff[(k, a)] / full
        } else {
            0.0
        }
    });
    Ok(SystemModes {
        frequencies_hz,
        n_rigid,
        shapes: e.vectors,
        dofs,
        constrained: ConstrainedModes {
            frequencies_hz: c
                .eigenvalues
                .iter()
                .map(|l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
                .collect(),
            participation: G,
            effective_mass: eff,
            effective_mass_fraction: frac,
            rigid_mass: std::array::from_fn(|a| Mrr[(a, a)]),
        },
    })
}

/// How much the choice of `hinge_rotation` matters for a model: the
/// free-free frequencies with the other choice, compared mode by mode.
#[derive(Debug, Clone)]
pub struct HingeRotationEffect {
    /// The `hinge_rotation` value of the alternative model.
    pub alternative: bool,
    /// Free-free frequencies of the alternative model, Hz.
    pub frequencies_hz: Vec<f64>,
    /// Per elastic mode, `(f_alt - f) / f`.
    pub relative_difference: Vec<f64>,
}

/// Assemble the same spacecraft with `hinge_rotation` toggled and compare the
/// system frequencies. `None` when no appendage hangs on the flexible body
/// (the choice then changes nothing).
pub fn hinge_rotation_effect(
    asm: &super::Assembler,
    model: &SystemModel,
    modes: &SystemModes,
    hinge_kinds: &[HingeKind],
) -> Result<Option<HingeRotationEffect>> {
    let on_body = asm
        .spacecraft
        .appendages
        .iter()
        .any(|a| matches!(a.mount, crate::model::Mount::BodyGrid(_)));
    if !on_body {
        return Ok(None);
    }
    let mut alt = asm.clone();
    alt.spacecraft.hinge_rotation = !asm.spacecraft.hinge_rotation;
    let m2 = alt.assemble_at(&model.angles)?;
    let s2 = system_modes(&m2, hinge_kinds)?;
    let relative_difference = modes
        .frequencies_hz
        .iter()
        .zip(&s2.frequencies_hz)
        .skip(modes.n_rigid)
        .map(|(a, b)| (b - a) / a)
        .collect();
    Ok(Some(HingeRotationEffect {
        alternative: alt.spacecraft.hinge_rotation,
        frequencies_hz: s2.frequencies_hz,
        relative_difference,
    }))
}
