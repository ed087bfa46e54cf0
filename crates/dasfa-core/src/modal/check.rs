//! The invariants of one component computed two ways (nodal masses + shapes,
//! and rigid mass matrix + participation factors) and how far apart they are:
//! a model whose lumped masses miss structural mass shows up here.

use nalgebra::Vector3;

use super::{Invariants, ModalData};
use crate::error::Result;

/// One invariant computed two ways, and how far apart they are.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Discrepancy {
    /// `m`, `s`, `J`, `L` or `H`.
    pub quantity: &'static str,
    /// `max |lumped - gpwg| / max(|gpwg|)` over the entries (dimensionless).
    pub relative: f64,
    /// `max |lumped - gpwg|` over the entries, SI.
    pub absolute: f64,
}

/// The invariants from nodal masses + shapes and from GPWG + participation,
/// about `reference_point`, and their discrepancy per quantity.
#[derive(Debug, Clone)]
pub struct InvariantCheck {
    /// From CONM2 masses and the mode shapes.
    pub lumped: Invariants,
    /// From the rigid mass matrix and the participation factors.
    pub consistent: Invariants,
    /// Per quantity `m, s, J, L, H`.
    pub discrepancies: Vec<Discrepancy>,
}

/// Compute both routes when `data` holds what each needs; `None` otherwise.
/// A model whose lumped masses miss structural mass shows up here.
pub fn check_invariants(
    data: &ModalData,
    reference_point: &Vector3<f64>,
) -> Result<Option<InvariantCheck>> {
    if data.masses.is_none()
        || data.shapes.is_none()
        || data.rigid_mass.is_none()
        || data.participation.is_none()
    {
        return Ok(None);
    }
    let a = data.invariants_lumped(reference_point)?;
    let b = data.invariants_from_participation(reference_point)?;
    let d = |q: &'static str, x: &[f64], y: &[f64]| {
        let abs = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        let scale = y.iter().map(|v| v.abs()).fold(0.0, f64::max);
        Discrepancy {
            quantity: q,
            relative: if scale > 0.0 { abs / scale } else { abs },
            absolute: abs,
        }
    };
    // Participation signs are per mode arbitrary only up to the shapes' sign,
    // which both routes share: compare directly.
    let discrepancies = vec![
        d("m", &[a.m], &[b.m]),
        d("s", a.s.as_slice(), b.s.as_slice()),
        d("J", a.J.as_slice(), b.J.as_slice()),
        d("L", a.L.as_slice(), b.L.as_slice()),
        d("H", a.H.as_slice(), b.H.as_slice()),
    ];
    Ok(Some(InvariantCheck {
        lumped: a,
        consistent: b,
        discrepancies,
    }))
}
