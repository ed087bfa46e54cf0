//! model.json: the self-describing output of `dasfa build`
//! (`docs/model-json.md` lists every key): the assembled model, its
//! components, system modes, completeness and, when asked, the system-level
//! reduction ([`insert_reduction`], [`super::reduction_json`]).
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Vector3};
use serde_json::{json, Map, Value};

use super::json::matrix;
use crate::assembly::{
    AppendageCoefficients, Assembler, ComponentView, HingeRotationEffect, SystemModel, SystemModes,
};
use crate::model::Mount;

/// The `schema` value of model.json.
pub const SCHEMA: &str = "dasfa-model";
/// The schema version written.
pub const SCHEMA_VERSION: u32 = 1;

fn m3(m: &Matrix3<f64>) -> Value {
    json!([
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]]
    ])
}

fn v3(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

fn app_coeffs(c: &AppendageCoefficients) -> Map<String, Value> {
    let mut o = Map::new();
    o.insert("F_tai".into(), matrix(&c.F_tai));
    o.insert("F_sai".into(), matrix(&c.F_sai));
    o.insert("R_sai".into(), matrix(&c.R_sai));
    o.insert("I_ai".into(), matrix(&c.I_ai));
    o.insert("F_ai".into(), matrix(&c.F_ai));
    o.insert("F_aib".into(), matrix(&c.F_aib));
    o.insert("F_fai".into(), matrix(&c.F_fai));
    o
}

/// One entry of model.json's `components`: a flexible component's data,
/// invariants about its reference point and completeness about its clamp
/// grid (`interface_grid` for the body, `clamp_grid` for an appendage).
fn component_json(c: &ComponentView<'_>) -> Value {
    let (data, inv) = (c.data, c.invariants);
    let comp = c.completeness();
    json!({
        "name": c.name,
        "kind": c.kind.name(),
        "source": data.origin,
        "reference_point": v3(&inv.reference_point),
        "n_modes": inv.n_modes(),
        "mode_ids": data.mode_ids,
        "frequencies_hz": data.frequencies_hz,
        "damping": c.damping,
        "mass": inv.m,
        "first_moment": v3(&inv.s),
        "inertia": m3(&inv.J),
        "L": matrix(&inv.L),
        "H": matrix(&inv.H),
        "invariants_from": inv.source,
        "completeness": {
            "translation": comp.translation,
            "rotation": comp.rotation,
            "about": c.kind.clamp_key(),
        },
        "effective_mass_fraction": comp.mode_fractions,
        "selection": c.selection,
        "notes": data.notes,
    })
}

/// Build the model.json document.
pub fn model_json(
    asm: &Assembler,
    model: &SystemModel,
    modes: &SystemModes,
    effect: Option<&HingeRotationEffect>,
) -> Value {
    let sc = &asm.spacecraft;
    let sysc = &model.coefficients.system;
    let mut system_coeffs = Map::new();
    system_coeffs.insert("m_s".into(), matrix(&sysc.m_s));
    system_coeffs.insert("S_vw".into(), matrix(&sysc.S_vw));
    system_coeffs.insert("I_s".into(), matrix(&sysc.I_s));
    system_coeffs.insert("F_tb".into(), matrix(&sysc.F_tb));
    system_coeffs.insert("F_sb".into(), matrix(&sysc.F_sb));
    system_coeffs.insert("F_b".into(), matrix(&sysc.F_b));

    let components: Vec<Value> = asm.components().iter().map(component_json).collect();
    let mut appendages = Vec::new();
    for (i, a) in sc.appendages.iter().enumerate() {
        let p = &model.placements[i];
        let mut coeffs = app_coeffs(&model.coefficients.appendages[i]);
        for (k, v) in &system_coeffs {
            coeffs.insert(k.clone(), v.clone());
        }
        appendages.push(json!({
            "name": a.name,
            "mount": match a.mount {
                Mount::Core(pt) => json!({"core": v3(&pt)}),
                Mount::BodyGrid(g) => json!({"body_grid": g.0}),
            },
            "clamp_grid": a.clamp.0,
            "hinge": {
                "kind": a.hinge.kind,
                "axis": v3(&a.hinge.axis),
                "angle_rad": p.theta,
                "angle_deg": p.theta.to_degrees(),
                "stiffness": a.hinge.stiffness,
                "damping": a.hinge.damping,
                "dof": model.layout.hinge[i],
            },
            "R_BA": m3(&p.C),
            "R_BA0": m3(&a.R_BA0),
            "r": v3(&p.r),
            "dofs": [model.layout.appendages[i].start, model.layout.appendages[i].end],
            "coefficients": Value::Object(coeffs),
        }));
    }
    let cm = &modes.constrained;
    let mut angles = Map::new();
    let mut angles_deg = Map::new();
    for (a, th) in sc.appendages.iter().zip(&model.angles) {
        angles.insert(a.name.clone(), (*th).into());
        angles_deg.insert(a.name.clone(), th.to_degrees().into());
    }
    let effect = effect.map(|e| {
        json!({
            "alternative_hinge_rotation": e.alternative,
            "frequencies_hz": e.frequencies_hz,
            "relative_difference": e.relative_difference,
        })
    });
    json!({
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "dasfa_version": crate::VERSION,
        "name": model.name,
        "units": {"length": "m", "mass": "kg", "time": "s", "angle": "rad"},
        "hinge_rotation": model.hinge_rotation,
        "reference_point": v3(&model.reference_point),
        "total_mass": model.total_mass,
        "center_of_mass": v3(&model.center_of_mass),
        "n_dofs": model.layout.n,
        "dof_names": model.dof_names,
        "hinge_angles": Value::Object(angles),
        "hinge_angles_deg": Value::Object(angles_deg),
        "mass_matrix": matrix(&model.mass_matrix),
        "stiffness_matrix": matrix(&model.stiffness_matrix),
        "damping_matrix": matrix(&model.damping_matrix),
        "system_modes": {
            "frequencies_hz": modes.frequencies_hz,
            "n_rigid": modes.n_rigid,
            "dofs": modes.dofs,
            "shapes": matrix(&modes.shapes),
            "core_fixed": {
                "frequencies_hz": cm.frequencies_hz,
                "effective_mass": matrix(&cm.effective_mass),
                "effective_mass_fraction": matrix(&cm.effective_mass_fraction),
                "cumulative_effective_mass_fraction": matrix(&cm.cumulative_fraction()),
                "rigid_mass": cm.rigid_mass,
            },
        },
        "hinge_rotation_effect": effect,
        "completeness_check": {
            "target": crate::reduction::COMPLETENESS_TARGET,
            "below_target": crate::reduction::completeness_shortfalls(
                asm,
                crate::reduction::COMPLETENESS_TARGET,
            ),
        },
        "components": components,
        "appendages": appendages,
        "coefficients": Value::Object(system_coeffs),
    })
}

/// Add the system-level reduction (report and reduced matrices, see
/// [`super::reduction_json::reduction_json`]) to a model.json document as `reduction`.
pub fn insert_reduction(doc: &mut Value, reduction: Value) {
    if let Value::Object(o) = doc {
        o.insert("reduction".into(), reduction);
    }
}
