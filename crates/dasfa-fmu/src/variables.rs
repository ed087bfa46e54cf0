//! The FMU's variables, one table for the writer (modelDescription.xml) and
//! the library (value references): inputs, outputs, then parameters, the
//! value reference of each its index in the table.

use std::collections::BTreeMap;

use dasfa_core::error::{Error, Result};
use dasfa_core::model::{HingeKind, Spacecraft};
use dasfa_core::sim::{Equations, Integrator, Scenario};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// What a variable is to the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the host before each step (N, N m), held over the step.
    Input,
    /// Read by the host after each step.
    Output,
    /// Set before initialization (fixed afterwards).
    Parameter,
}

/// A parameter's meaning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// `initial.q_w` .. `initial.q_z`: the initial attitude `q_NB` (normalised at initialization).
    Quaternion(usize),
    /// `initial.rate_x` ..: the initial body rate, rad/s, B.
    Rate(usize),
    /// `initial.hinge_angle:NAME`: the initial hinge angle of appendage `i`, rad.
    HingeAngle(usize),
    /// `initial.hinge_rate:NAME`: the initial rate of free hinge `i`, rad/s.
    HingeRate(usize),
    /// `integrator.method`: 1 rk4, 2 dopri5, 3 rosw.
    Integrator,
    /// `integrator.step`: the rk4 step, s.
    Step,
    /// `integrator.rtol`: relative tolerance of dopri5 / rosw.
    Rtol,
    /// `integrator.atol`: absolute tolerance of dopri5 / rosw.
    Atol,
    /// `integrator.max_step`: largest adaptive step, s (0: none).
    MaxStep,
    /// `equations`: 1 full, 2 paper.
    Equations,
}

/// One scalar variable.
#[derive(Debug, Clone)]
pub struct Variable {
    /// FMI name (`torque_z`, `omega_x`, `initial.q_w`).
    pub name: String,
    /// Input, output or parameter.
    pub causality: Causality,
    /// The parameter's meaning (parameters only).
    pub param: Option<Param>,
    /// An FMI Integer (else Real).
    pub integer: bool,
    /// Unit name of modelDescription.xml's `UnitDefinitions` (`N.m`, `rad/s`), if any.
    pub unit: Option<&'static str>,
    /// One line for modelDescription.xml.
    pub description: String,
    /// Start value (inputs and parameters).
    pub start: f64,
    /// An output that depends directly on the inputs (a node acceleration).
    pub feedthrough: bool,
}

/// The units the variables use, with their SI base-unit exponents
/// `(kg, m, s, rad)` for modelDescription.xml.
pub const UNITS: [(&str, [i32; 4]); 9] = [
    ("s", [0, 0, 1, 0]),
    ("1", [0, 0, 0, 0]),
    ("rad", [0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 1]),
    ("m", [0, 1, 0, 0]),
    ("m/s", [0, 1, -1, 0]),
    ("m/s2", [0, 1, -2, 0]),
    ("N", [1, 1, -2, 0]),
    ("N.m", [1, 2, -2, 0]),
];

/// Unit and description of input channel `name`.
fn input_unit(name: &str) -> (&'static str, String) {
    if let Some(a) = name.strip_prefix("hinge_rate_command:") {
        (
            "rad/s",
            format!("commanded rate of the driven hinge {a}, held over each step (a change after the first step is a momentum-conserving jump)"),
        )
    } else if name.starts_with("force") {
        (
            "N",
            format!("force {name}, held over each step (B components)"),
        )
    } else {
        (
            "N.m",
            format!("torque {name}, held over each step (B components)"),
        )
    }
}

/// Unit, description and direct feedthrough of output sensor `name`
/// (names: dasfa_core::sim::Controller).
fn output_unit(name: &str) -> (Option<&'static str>, String, bool) {
    let node = name.split_once('@');
    if let Some((q, at)) = node {
        let what = q.split('_').next().unwrap_or(q);
        return match what {
            "rate" => (Some("rad/s"), format!("gyro at {at}, B"), false),
            "vel" => (Some("m/s"), format!("velocity of node {at}, B"), false),
            "acc" => (Some("m/s2"), format!("accelerometer at {at}, B"), true),
            _ => (
                Some("m"),
                format!("elastic displacement of node {at}, B"),
                false,
            ),
        };
    }
    if name.starts_with("q_") {
        return (
            Some("1"),
            format!("attitude quaternion q_NB, {name}"),
            false,
        );
    }
    if let Some(a) = name.strip_prefix("hinge_angle:") {
        return (Some("rad"), format!("hinge angle of {a}"), false);
    }
    if let Some(a) = name.strip_prefix("hinge_rate:") {
        return (Some("rad/s"), format!("hinge rate of {a}"), false);
    }
    if let Some(m) = name.strip_prefix("modes:") {
        return (
            None,
            format!("modal coordinate eta {m} (mass-normalised, kg^0.5 m)"),
            false,
        );
    }
    if let Some(m) = name.strip_prefix("mode_rates:") {
        return (
            None,
            format!("modal rate {m} (mass-normalised, kg^0.5 m/s)"),
            false,
        );
    }
    let (u, d) = match name.split('_').next().unwrap_or("") {
        "omega" | "rate" => ("rad/s", "body rate omega, B"),
        "velocity" => ("m/s", "velocity of O, B"),
        "position" => ("m", "position of O, N"),
        _ => ("rad", "rotation vector of q_NB"),
    };
    (Some(u), d.to_string(), false)
}

/// The method code of `integrator.method`.
fn method_code(m: &Integrator) -> f64 {
    match m {
        Integrator::Rk4 { .. } => 1.0,
        Integrator::Dopri5 { .. } => 2.0,
        Integrator::Rosw { .. } => 3.0,
        Integrator::Expo { .. } => 4.0,
    }
}

/// The variable table of an FMU of `sc` with `inputs` and `outputs`, the
/// parameters starting at `defaults`' initial state, integrator and equations.
pub fn variables(
    sc: &Spacecraft,
    inputs: &[String],
    outputs: &[String],
    defaults: &Scenario,
) -> Vec<Variable> {
    let mut v = Vec::new();
    for name in inputs {
        let (u, d) = input_unit(name);
        // a commanded hinge starts at its model rate (the plant's initial state)
        let start = name
            .strip_prefix("hinge_rate_command:")
            .and_then(|a| sc.appendage_index(a))
            .map_or(0.0, |i| sc.appendages[i].hinge.rate);
        v.push(Variable {
            name: name.clone(),
            causality: Causality::Input,
            param: None,
            integer: false,
            unit: Some(u),
            description: d,
            start,
            feedthrough: false,
        });
    }
    for name in outputs {
        let (unit, description, feedthrough) = output_unit(name);
        v.push(Variable {
            name: name.clone(),
            causality: Causality::Output,
            param: None,
            integer: false,
            unit,
            description,
            start: 0.0,
            feedthrough,
        });
    }
    let mut param = |name: String, p: Param, unit: Option<&'static str>, d: &str, start: f64| {
        v.push(Variable {
            name,
            causality: Causality::Parameter,
            param: Some(p),
            integer: matches!(p, Param::Integrator | Param::Equations),
            unit,
            description: d.to_string(),
            start,
            feedthrough: false,
        })
    };
    let ini = &defaults.initial;
    let q = ini.attitude.quaternion();
    for (i, (c, x)) in ["w", "x", "y", "z"]
        .iter()
        .zip([q.w, q.i, q.j, q.k])
        .enumerate()
    {
        param(
            format!("initial.q_{c}"),
            Param::Quaternion(i),
            Some("1"),
            "initial attitude q_NB (normalised at initialization)",
            x,
        );
    }
    for (i, c) in ["x", "y", "z"].iter().enumerate() {
        param(
            format!("initial.rate_{c}"),
            Param::Rate(i),
            Some("rad/s"),
            "initial body rate, B",
            ini.rate[i],
        );
    }
    for (i, a) in sc.appendages.iter().enumerate() {
        let angle = ini
            .hinge_angles
            .get(&a.name)
            .copied()
            .unwrap_or(a.hinge.angle);
        param(
            format!("initial.hinge_angle:{}", a.name),
            Param::HingeAngle(i),
            Some("rad"),
            &format!(
                "initial hinge angle of {} ({} hinge; the model is assembled there)",
                a.name,
                a.hinge.kind.name()
            ),
            angle,
        );
        if a.hinge.kind == HingeKind::Free {
            param(
                format!("initial.hinge_rate:{}", a.name),
                Param::HingeRate(i),
                Some("rad/s"),
                &format!("initial hinge rate of {}", a.name),
                ini.hinge_rates.get(&a.name).copied().unwrap_or(0.0),
            );
        }
    }
    let (step, rtol, atol, max_step) = match defaults.method {
        Integrator::Rk4 { step } => (step, 1e-8, 1e-10, 0.0),
        Integrator::Dopri5 {
            rtol,
            atol,
            max_step,
            ..
        }
        | Integrator::Rosw {
            rtol,
            atol,
            max_step,
            ..
        }
        | Integrator::Expo {
            rtol,
            atol,
            max_step,
            ..
        } => (1e-3, rtol, atol, max_step),
    };
    param(
        "integrator.method".into(),
        Param::Integrator,
        None,
        "1 = rk4 (fixed step integrator.step), 2 = dopri5, 3 = rosw, 4 = expo (adaptive, integrator.rtol / atol)",
        method_code(&defaults.method),
    );
    param(
        "integrator.step".into(),
        Param::Step,
        Some("s"),
        "rk4 step",
        step,
    );
    param(
        "integrator.rtol".into(),
        Param::Rtol,
        Some("1"),
        "relative tolerance (dopri5, rosw)",
        rtol,
    );
    param(
        "integrator.atol".into(),
        Param::Atol,
        None,
        "absolute tolerance (dopri5, rosw)",
        atol,
    );
    param(
        "integrator.max_step".into(),
        Param::MaxStep,
        Some("s"),
        "largest adaptive step (0: no limit)",
        max_step,
    );
    param(
        "equations".into(),
        Param::Equations,
        None,
        "1 = full (all terms of docs/theory.md section 4), 2 = paper",
        match defaults.equations {
            Equations::Full => 1.0,
            Equations::Paper => 2.0,
        },
    );
    v
}

/// The scenario (initial state, integrator, equations) the parameter
/// `values` (one per variable of `vars`, by value reference) describe;
/// errors name the parameter and what was expected.
pub fn scenario_of(sc: &Spacecraft, vars: &[Variable], values: &[f64]) -> Result<Scenario> {
    let mut s = Scenario::new(1.0);
    let mut q = [0.0; 4];
    let mut rate = Vector3::zeros();
    let mut angles = BTreeMap::new();
    let mut rates = BTreeMap::new();
    let (mut method, mut step, mut rtol, mut atol, mut max_step) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (var, &x) in vars.iter().zip(values) {
        let Some(p) = var.param else { continue };
        let bad =
            |why: &str| Error::invalid(format!("parameter `{}`", var.name), format!("{x}: {why}"));
        if !x.is_finite() {
            return Err(bad("expected a finite number"));
        }
        match p {
            Param::Quaternion(i) => q[i] = x,
            Param::Rate(i) => rate[i] = x,
            Param::HingeAngle(i) => {
                angles.insert(sc.appendages[i].name.clone(), x);
            }
            Param::HingeRate(i) => {
                rates.insert(sc.appendages[i].name.clone(), x);
            }
            Param::Integrator => {
                if ![1.0, 2.0, 3.0].contains(&x) {
                    return Err(bad("expected 1 (rk4), 2 (dopri5) or 3 (rosw)"));
                }
                method = x
            }
            Param::Step => step = x,
            Param::Rtol => rtol = x,
            Param::Atol => atol = x,
            Param::MaxStep => max_step = x,
            Param::Equations => {
                s.equations = match x {
                    1.0 => Equations::Full,
                    2.0 => Equations::Paper,
                    _ => return Err(bad("expected 1 (full) or 2 (paper)")),
                }
            }
        }
        let positive = matches!(p, Param::Step | Param::Rtol | Param::Atol);
        if positive && x <= 0.0 {
            return Err(bad("expected a value > 0"));
        }
        if p == Param::MaxStep && x < 0.0 {
            return Err(bad("expected a value >= 0 (0: no limit)"));
        }
    }
    let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
    if quat.norm() < 1e-12 {
        return Err(Error::invalid(
            "parameter `initial.q_w` .. `initial.q_z`",
            "the initial quaternion is zero: expected a unit quaternion",
        ));
    }
    s.initial.attitude = UnitQuaternion::from_quaternion(quat);
    s.initial.rate = rate;
    s.initial.hinge_angles = angles;
    s.initial.hinge_rates = rates;
    s.method = match method as i64 {
        1 => Integrator::Rk4 { step },
        2 => Integrator::Dopri5 {
            rtol,
            atol,
            initial_step: 0.0,
            max_step,
        },
        4 => Integrator::Expo {
            rtol,
            atol,
            initial_step: 0.0,
            max_step,
        },
        _ => Integrator::Rosw {
            rtol,
            atol,
            initial_step: 0.0,
            max_step,
        },
    };
    Ok(s)
}
