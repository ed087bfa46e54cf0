//! The modal mass `G = Phi^T M Phi` of the lumped mass model and the
//! symmetric (Loewdin) re-orthonormalisation `Phi <- Phi G^(-1/2)`.
//!
//! Printed shapes (7 significant digits in an f06 or punch file) are
//! mass-orthonormal only to the printed precision: `G = I + E` with
//! `|E| ~ 1e-7 .. 1e-6`. The assembly and the simulation take the modal mass
//! as exactly `I` (docs/theory.md section 2). When the nodal masses are the whole
//! mass matrix the modes were normalised with, `Phi G^(-1/2)` is the
//! M-orthonormal basis nearest to the printed one (the symmetric choice: no
//! mode is preferred), so the model's modal mass is `I` to rounding.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DMatrixView, SymmetricEigen};

use super::ModalData;
use crate::error::{Error, Result};

/// Largest `max |G - I|` that is taken as printing error; beyond it the
/// nodal masses are not the mass matrix the modes were normalised with
/// (structural mass missing, CG offsets or coupled mass terms dropped) and
/// the shapes are left alone.
pub const PRINT_TOLERANCE: f64 = 1e-4;

/// What [`ModalData::orthonormalize_lumped`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orthonormalization {
    /// `max |G_kl - delta_kl|` of the shapes as read (dimensionless).
    pub deviation_before: f64,
    /// The same after the correction (rounding level, ~1e-15).
    pub deviation_after: f64,
    /// `max |Phi' - Phi| / max |Phi|` over all entries (dimensionless).
    pub shape_change: f64,
    /// True when the shapes were replaced by `Phi G^(-1/2)`.
    pub applied: bool,
}

impl ModalData {
    /// The modal mass matrix `G = Phi^T M Phi` (n x n, dimensionless for
    /// mass-normalised shapes) of the lumped mass model: nodal masses `m_j`
    /// on the translations, rotary inertias `J_j` on the rotations. `None`
    /// without nodal masses or shapes.
    pub fn modal_mass_lumped(&self) -> Option<DMatrix<f64>> {
        let (Some(m), Some(s)) = (&self.masses, &self.shapes) else {
            return None;
        };
        let (n, nn) = (s.n_modes(), s.n_nodes());
        if m.len() != nn {
            return None;
        }
        // Phi as a (6 N) x n column-major view (one mode per column, no copy),
        // M Phi node by node, then one matrix product.
        let phi = DMatrixView::from_slice(s.as_slice(), 6 * nn, n);
        let mut mphi = DMatrix::zeros(6 * nn, n);
        for k in 0..n {
            for j in 0..nn {
                let v = s.at(k, j);
                for a in 0..3 {
                    mphi[(6 * j + a, k)] = m[j] * v[a];
                }
                if let Some(ri) = &self.rotary_inertia {
                    let J = &ri[j];
                    for a in 0..3 {
                        mphi[(6 * j + 3 + a, k)] =
                            J[(a, 0)] * v[3] + J[(a, 1)] * v[4] + J[(a, 2)] * v[5];
                    }
                }
            }
        }
        let G = phi.transpose() * mphi;
        Some((&G + G.transpose()) * 0.5)
    }

    /// Replace the shapes by `Phi G^(-1/2)` (G from
    /// [`ModalData::modal_mass_lumped`]) when `max |G - I| <= tolerance`, so
    /// that the lumped modal mass is `I` to rounding; participation factors,
    /// frequencies and masses are unchanged. `None` without nodal masses or
    /// shapes; `applied = false` when the deviation exceeds `tolerance`.
    pub fn orthonormalize_lumped(&mut self, tolerance: f64) -> Result<Option<Orthonormalization>> {
        let Some(G) = self.modal_mass_lumped() else {
            return Ok(None);
        };
        let n = G.nrows();
        let dev = |G: &DMatrix<f64>| {
            let mut d: f64 = 0.0;
            for k in 0..n {
                for l in 0..n {
                    let e = if k == l { 1.0 } else { 0.0 };
                    d = d.max((G[(k, l)] - e).abs());
                }
            }
            d
        };
        let before = dev(&G);
        if !before.is_finite() || before > tolerance || n == 0 {
            return Ok(Some(Orthonormalization {
                deviation_before: before,
                deviation_after: before,
                shape_change: 0.0,
                applied: false,
            }));
        }
        let eig = SymmetricEigen::new(G);
        if !eig.eigenvalues.iter().all(|l| *l > 0.0) {
            return Err(Error::invalid(
                self.name.clone(),
                "modal mass Phi^T M Phi of the nodal masses is not positive definite",
            ));
        }
        let inv_sqrt = DMatrix::from_diagonal(&eig.eigenvalues.map(|l| 1.0 / l.sqrt()));
        let W = &eig.eigenvectors * inv_sqrt * eig.eigenvectors.transpose();
        let s = self.shapes.as_mut().expect("shapes checked above");
        let rows = 6 * s.n_nodes();
        let old = DMatrixView::from_slice(s.as_slice(), rows, n);
        let scale = old.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let new = old * W;
        let change = (&new - old).iter().fold(0.0f64, |a, x| a.max(x.abs()));
        s.as_mut_slice().copy_from_slice(new.as_slice());
        let after = self.modal_mass_lumped().map_or(0.0, |G| dev(&G));
        Ok(Some(Orthonormalization {
            deviation_before: before,
            deviation_after: after,
            shape_change: if scale > 0.0 { change / scale } else { 0.0 },
            applied: true,
        }))
    }
}
