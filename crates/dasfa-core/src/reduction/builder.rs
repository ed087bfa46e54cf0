//! TEMPORARY: the default-channel linear model the reduction module works on
//! until the general linear-model builder (`crate::linear`, branch `linsim`)
//! lands. Replace [`default_channels`] by that builder's output; nothing else
//! in `reduction` depends on how the [`SecondOrderModel`] was made.
//!
//! Channels: inputs `torque_x, torque_y, torque_z` (torque about `O`, N m, B
//! axes); outputs `attitude_x..z` (small rotation `phi`, rad) and `rate_x..z`
//! (`omega`, rad/s). Translation is eliminated by momentum conservation
//! (no force acts: `v = -M_vv^-1 M_v* nu_*`), i.e. the mass matrix is the
//! Schur complement of its `v` block. Driven hinges are held (removed).
#![allow(non_snake_case)]

use nalgebra::DMatrix;

use crate::assembly::SystemModel;
use crate::error::{Error, Result};
use crate::linear::SecondOrderModel;
use crate::model::HingeKind;

/// The attitude-plus-modes model with torque at `O` in and attitude and rate
/// out (see the module docs). `hinge_kinds` has one entry per appendage.
pub fn default_channels(
    model: &SystemModel,
    hinge_kinds: &[HingeKind],
) -> Result<SecondOrderModel> {
    let n = model.layout.n;
    let M = &model.mass_matrix;
    let K = &model.stiffness_matrix;
    let D = &model.damping_matrix;
    if M.nrows() != n || K.nrows() != n || D.nrows() != n || n < 6 {
        return Err(Error::invalid(
            &model.name,
            format!("system matrices do not match the {n} DOFs of the layout"),
        ));
    }
    let mut held = vec![false; n];
    for (i, h) in model.layout.hinge.iter().enumerate() {
        if let (Some(d), Some(HingeKind::Driven)) = (h, hinge_kinds.get(i)) {
            held[*d] = true;
        }
    }
    // Coordinates, rigid ones first: attitude, spring-less free hinges, then the rest.
    let mut order: Vec<usize> = (3..6).collect();
    let hinges: Vec<usize> = model
        .layout
        .hinge
        .iter()
        .flatten()
        .copied()
        .filter(|d| !held[*d])
        .collect();
    order.extend(hinges.iter().copied().filter(|&d| K[(d, d)] == 0.0));
    let n_rigid = order.len();
    order.extend(hinges.iter().copied().filter(|&d| K[(d, d)] != 0.0));
    order.extend((6..n).filter(|d| !held[*d] && !hinges.contains(d)));
    let nq = order.len();
    let sub = |A: &DMatrix<f64>, r: &[usize], c: &[usize]| {
        DMatrix::from_fn(r.len(), c.len(), |i, j| A[(r[i], c[j])])
    };
    let v = [0usize, 1, 2];
    let Mvv = sub(M, &v, &v);
    let Mvq = sub(M, &v, &order);
    let Mvv_inv = Mvv.try_inverse().ok_or_else(|| {
        Error::numerical("linear model", "the translational mass block is singular")
    })?;
    let Mq = sub(M, &order, &order) - Mvq.transpose() * Mvv_inv * &Mvq;
    let Mq = (&Mq + Mq.transpose()) * 0.5;
    let Kq = sub(K, &order, &order);
    let Dq = sub(D, &order, &order);
    let dof_names: Vec<String> = order
        .iter()
        .map(|&d| match d {
            3 => "phi_x".to_string(),
            4 => "phi_y".to_string(),
            5 => "phi_z".to_string(),
            _ => model
                .dof_names
                .get(d)
                .cloned()
                .unwrap_or_else(|| format!("q{d}")),
        })
        .collect();
    let mut B_u = DMatrix::zeros(nq, 3);
    let mut C_q = DMatrix::zeros(6, nq);
    let mut C_v = DMatrix::zeros(6, nq);
    for a in 0..3 {
        B_u[(a, a)] = 1.0;
        C_q[(a, a)] = 1.0;
        C_v[(3 + a, a)] = 1.0;
    }
    let axes = ["x", "y", "z"];
    Ok(SecondOrderModel {
        M: Mq,
        D: Dq,
        K: Kq,
        B_u,
        C_q,
        C_v,
        C_a: DMatrix::zeros(6, nq),
        dof_names,
        input_names: axes.iter().map(|a| format!("torque_{a}")).collect(),
        output_names: axes
            .iter()
            .map(|a| format!("attitude_{a}"))
            .chain(axes.iter().map(|a| format!("rate_{a}")))
            .collect(),
        n_rigid,
    })
}
