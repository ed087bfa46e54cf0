//! The participation pass as it was before the node-blocked kernel (a verbatim
//! copy of `mode_participation` and its caller's loop at commit 5eae598), kept
//! so that `invariants_npy` can time "before" and "after" in the same run.
#![allow(non_snake_case)]

use dasfa_core::modal::ModalData;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// `[L (3), H (3), generalised mass]` per mode about `reference_point`, the
/// old way: rayon over modes, one pass per mode over the translations, a
/// second over the rotations when there are rotary inertias. Also does the old
/// nodal pass (`m`, `s`, `J` with a `HashSet` of clamped nodes) so that the
/// work matches `invariants_lumped`; returns the per-mode columns.
pub fn participation_before(data: &ModalData, reference_point: &Vector3<f64>) -> Vec<[f64; 7]> {
    let (Some(masses), Some(shapes)) = (&data.masses, &data.shapes) else {
        return Vec::new();
    };
    let nn = data.n_nodes();
    let clamped: std::collections::HashSet<_> = data.clamped.iter().copied().collect();
    let mut m = 0.0;
    let mut s = Vector3::zeros();
    let mut J = Matrix3::zeros();
    let mut m_free = 0.0;
    let mut J_free = Matrix3::zeros();
    let mut mrho = Vec::with_capacity(nn);
    for j in 0..nn {
        let rho = data.positions[j] - reference_point;
        let mj = masses[j];
        let mut Jj = mj * (rho.dot(&rho) * Matrix3::identity() - rho * rho.transpose());
        if let Some(ri) = &data.rotary_inertia {
            Jj += ri[j];
        }
        m += mj;
        s += mj * rho;
        J += Jj;
        if !clamped.contains(&data.node_ids[j]) {
            m_free += mj;
            J_free += Jj;
        }
        mrho.push([mj * rho.x, mj * rho.y, mj * rho.z]);
    }
    std::hint::black_box((m, s, J, m_free, J_free));
    let rot = data.rotary_inertia.as_deref();
    (0..shapes.n_modes())
        .into_par_iter()
        .map(|k| mode_participation(shapes.mode(k), masses, &mrho, rot))
        .collect()
}

#[inline]
fn mode_participation(
    mode: &[f64],
    masses: &[f64],
    mrho: &[[f64; 3]],
    rot: Option<&[Matrix3<f64>]>,
) -> [f64; 7] {
    let (mut lx, mut ly, mut lz) = (0.0, 0.0, 0.0);
    let (mut hx, mut hy, mut hz) = (0.0, 0.0, 0.0);
    let mut gm = 0.0;
    for ((v, &mj), r) in mode.chunks_exact(6).zip(masses).zip(mrho) {
        let (tx, ty, tz) = (v[0], v[1], v[2]);
        lx += mj * tx;
        ly += mj * ty;
        lz += mj * tz;
        // (m rho) x t
        hx += r[1] * tz - r[2] * ty;
        hy += r[2] * tx - r[0] * tz;
        hz += r[0] * ty - r[1] * tx;
        gm += mj * (tx * tx + ty * ty + tz * tz);
    }
    if let Some(rot) = rot {
        for (v, Jj) in mode.chunks_exact(6).zip(rot) {
            let w = Vector3::new(v[3], v[4], v[5]);
            let h = Jj * w;
            hx += h.x;
            hy += h.y;
            hz += h.z;
            gm += w.dot(&h);
        }
    }
    [lx, ly, lz, hx, hy, hz, gm]
}
