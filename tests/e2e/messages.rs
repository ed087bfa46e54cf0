//! Issue 10: numbers a user should not have to decode and messages in the
//! model.toml spelling, each pinned so that it fails if the old wording or
//! behaviour comes back.
#![allow(non_snake_case)]

use std::path::{Path, PathBuf};

use dasfa_core::assembly::{system_modes, Assembler};
use dasfa_core::linear::{NodeRef, SecondOrderModel, Translation};
use dasfa_core::model::{load_model, HingeKind};
use dasfa_core::sim::{parse_scenario, run_metadata, PdController, Sample, Simulation};
use dasfa_tests::spacecraft::{
    composite_spacecraft, linear_options, two_body_paddle, PADDLE_CORE_J, PADDLE_J,
};
use nalgebra::UnitQuaternion;

fn example(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples")
        .join(rel)
}

/// A grid that is not a node names the component and lists its grids.
#[test]
fn bad_node_lists_the_component_grid_ranges() {
    let doc = load_model(&example("dasfa2/model.toml")).unwrap();
    let e = NodeRef::resolve(&doc.spacecraft, "array_py:108").unwrap_err();
    assert_eq!(
        e.to_string(),
        "node `array_py:108`: grid 108 is not a node of `array_py` (grids 1-3, 100-106, 200-206)"
    );
    let e = NodeRef::resolve(&doc.spacecraft, "truss_module:99999").unwrap_err();
    assert_eq!(
        e.to_string(),
        "node `truss_module:99999`: grid 99999 is not a node of `truss_module` (grids 1-7, 116-120, 216-220)"
    );
}

/// A driven hinge is named as model.toml spells it, not by the enum variant.
#[test]
fn driven_hinge_channel_error_uses_the_model_toml_spelling() {
    let mut fs = composite_spacecraft(true);
    fs.spacecraft.appendages[0].hinge.kind = HingeKind::Driven;
    let name = fs.spacecraft.appendages[0].name.clone();
    let sc = &fs.spacecraft;
    let model = Assembler::new(sc).unwrap().assemble().unwrap();
    let input = format!("hinge_torque:{name}");
    let o = linear_options(&[&input], &["attitude"], Translation::Eliminate);
    let e = SecondOrderModel::from_system(sc, &model, &o).unwrap_err();
    let msg = e.to_string();
    assert_eq!(
        msg,
        format!("{input}: the hinge of `{name}` has kind = \"driven\"; only a hinge with kind = \"free\" is a coordinate of the linear model")
    );
    assert!(!msg.contains("Driven"), "{msg}");
}

fn run(scenario: &str) -> (Vec<Sample>, std::collections::BTreeMap<String, String>) {
    let sc = two_body_paddle();
    let asm = Assembler::new(&sc).unwrap();
    let s = parse_scenario(scenario, Path::new("pd.toml")).unwrap();
    let md = run_metadata(&sc.name, &s, 0.0);
    let mut sim = Simulation::new(&asm, &s).unwrap();
    let mut out: Vec<Sample> = Vec::new();
    sim.run(&mut out, &mut |_, _| {}).unwrap();
    (out, md)
}

/// Regression (issue 10): without `target_quaternion` the built-in PD
/// controller held the initial attitude, so a 5 degree initial error was
/// never corrected. The default target is the identity attitude, for the
/// scenario file and the Python `controller=` dict alike, and the log says so.
#[test]
fn pd_controller_default_target_is_the_identity_attitude() {
    // rigid core + rigid paddle about z: J_z = 80 kg m^2; w_n = 1 rad/s, zeta = 0.75
    let J = PADDLE_CORE_J + PADDLE_J;
    let kd = 1.5 * J;
    let text = format!(
        "duration = 20.0\nlog_interval = 0.5\n[integrator]\nmethod = \"rk4\"\nstep = 0.01\n[initial]\neuler_deg = [5.0, 0.0, 0.0]\n[controller]\nkp = {J:.1}\nkd = {kd:.1}\n"
    );
    let (out, md) = run(&text);
    let angle = |s: &Sample| {
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            s.quaternion[0],
            s.quaternion[1],
            s.quaternion[2],
            s.quaternion[3],
        ))
        .angle()
        .to_degrees()
    };
    assert!((angle(&out[0]) - 5.0).abs() < 1e-9);
    // torque at t = 0: -kp e, e = 2 sin(2.5 deg) about z
    let tau0 = out[0].control_torque[2];
    let expect = -J * 2.0 * 2.5f64.to_radians().sin();
    assert!((tau0 - expect).abs() < 1e-9 * J, "{tau0} vs {expect}");
    // second order, w_n = 1, zeta = 0.75: after 20 s the error is below 1e-4 of it
    let last = angle(out.last().unwrap());
    assert!(last < 5e-4, "attitude error after 20 s: {last} deg");
    assert_eq!(
        md["controller"],
        format!("quaternion_pd kp=[{J}, {J}, {J}] kd=[{kd}, {kd}, {kd}] torque_limit=none target_quaternion=[1, 0, 0, 0] (identity, the default)")
    );
    assert_eq!(
        parse_scenario(&text, Path::new("pd.toml"))
            .unwrap()
            .controller
            .unwrap()
            .target,
        PdController::DEFAULT_TARGET
    );
    // an explicit target equal to the initial attitude holds it
    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 5f64.to_radians());
    let held = format!(
        "{text}target_quaternion = [{}, {}, {}, {}]\n",
        q.w, q.i, q.j, q.k
    );
    let (out, md) = run(&held);
    assert!((angle(out.last().unwrap()) - 5.0).abs() < 1e-6);
    assert!(
        !md["controller"].contains("default"),
        "{}",
        md["controller"]
    );
}

/// The core-fixed table's figures: cumulative fractions end at the effective
/// masses' sum, which for complete components is the mass not held by the
/// core (the independent check is `core_fixed_effective_masses_sum_to_the_flexible_mass`).
#[test]
fn core_fixed_cumulative_fraction_ends_at_the_flexible_share() {
    let fs = composite_spacecraft(true);
    let asm = Assembler::new(&fs.spacecraft).unwrap();
    let model = asm.assemble().unwrap();
    let kinds: Vec<HingeKind> = fs
        .spacecraft
        .appendages
        .iter()
        .map(|a| a.hinge.kind)
        .collect();
    let c = system_modes(&model, &kinds).unwrap().constrained;
    let cum = c.cumulative_fraction();
    let n = cum.nrows();
    for a in 0..6 {
        let s: f64 = (0..n).map(|k| c.effective_mass[(k, a)]).sum();
        assert!((cum[(n - 1, a)] * c.rigid_mass[a] - s).abs() < 1e-10 * s.max(1.0));
        assert!((1..n).all(|k| cum[(k, a)] >= cum[(k - 1, a)]));
    }
    assert!((c.rigid_mass[0] - model.total_mass).abs() < 1e-12 * model.total_mass);
}
