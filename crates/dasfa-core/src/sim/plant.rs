//! The spacecraft as a steppable plant, for co-simulation (the FMU of
//! `dasfa fmu`, docs/fmu.md): named inputs held constant over a step,
//! `do_step(t, h)` integrating with the scenario's integrator through the
//! same right-hand side and the same integration loop as
//! [`Simulation::run_with`], named outputs read at the step's end.
//!
//! Inputs are actuator names of [`super::Controller`] (the linear module's
//! input channels with one axis: `torque_x`, `force_y`, `hinge_torque:NAME`,
//! `force_z@NODE`, `torque_x@NODE`; N or N m, B components; and
//! `hinge_rate_command:NAME`, the rate of a driven hinge, rad/s: a new rate
//! set after the first step is a momentum-conserving jump, see
//! [`Plant::set_input`]); outputs are its
//! sensor names (`q_w`, `omega_x`, `hinge_angle:NAME`, `modes:COMPONENT:K`,
//! `rate_z@NODE`, `disp_x@NODE`, `acc_y@NODE`, ...). A held input is the
//! zero-order hold of a sampled controller: [`Simulation::run_with`] with a
//! controller sampled every `h` commanding the same values gives the same
//! states (bit for bit with `rk4`).

use super::{integrate_with, ControlLoop, Controller, Flow, Rhs, Simulation, Stats};
use crate::assembly::Assembler;
use crate::error::{Error, Result};
use crate::sim::Scenario;

/// The controller slot of a [`Plant`]: its actuators are the plant's
/// inputs, its sensors the plant's outputs; the plant sets the held command
/// itself and never calls `update`.
struct Ports {
    inputs: Vec<String>,
    outputs: Vec<String>,
}

impl Controller for Ports {
    fn sensors(&self) -> Vec<String> {
        self.outputs.clone()
    }
    fn actuators(&self) -> Vec<String> {
        self.inputs.clone()
    }
    fn sample_interval(&self) -> Option<f64> {
        // any period: it only marks the command as held between samples
        Some(1.0)
    }
    fn update(&mut self, _t: f64, _s: &[f64], _a: &mut [f64]) -> Result<()> {
        Ok(())
    }
    fn describe(&self) -> String {
        "co-simulation inputs (held over each step)".to_string()
    }
}

/// A spacecraft plant stepped from outside (module docs).
pub struct Plant {
    sim: Simulation,
    ports: ControlLoop,
    inputs: Vec<String>,
    outputs: Vec<String>,
    t: f64,
    y: Vec<f64>,
    /// A step was taken since `new` / `reset` (a rate command is then a jump).
    stepped: bool,
    /// The inputs at `new` / `reset`: zero, and the initial rate of each
    /// commanded hinge.
    held0: Vec<f64>,
}

impl std::fmt::Debug for Plant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plant")
            .field("inputs", &self.inputs)
            .field("outputs", &self.outputs)
            .field("t", &self.t)
            .finish()
    }
}

impl Plant {
    /// The plant of `scenario` (initial state, integrator, equations,
    /// driven-hinge profiles; its own inputs and controller are not used)
    /// on `asm`'s spacecraft, with input channels `inputs` and output
    /// sensors `outputs`. Errors name the unknown channel or sensor.
    pub fn new(
        asm: &Assembler,
        scenario: &Scenario,
        inputs: &[String],
        outputs: &[String],
    ) -> Result<Plant> {
        let mut sc = scenario.clone();
        sc.inputs.clear();
        sc.controller = None;
        sc.control_interval = None;
        sc.outputs.clear();
        let sim = Simulation::new(asm, &sc)?;
        let ports = ControlLoop::new(
            asm,
            &sim,
            Box::new(Ports {
                inputs: inputs.to_vec(),
                outputs: outputs.to_vec(),
            }),
        )?;
        let y = sim.initial_state().to_vec();
        let nu0 = sim.dynamics.n() + 1;
        let held0: Vec<f64> = ports
            .wiring
            .actuators
            .iter()
            .map(|a| match a {
                super::Actuator::HingeRate(k) => y[nu0 + sim.driven[*k].1],
                super::Actuator::Force { .. } => 0.0,
            })
            .collect();
        ports.held.borrow_mut().clone_from(&held0);
        Ok(Plant {
            sim,
            ports,
            inputs: inputs.to_vec(),
            outputs: outputs.to_vec(),
            t: 0.0,
            y,
            stepped: false,
            held0,
        })
    }

    /// The input channel names, in the order of [`Plant::set_input`].
    pub fn input_names(&self) -> &[String] {
        &self.inputs
    }

    /// The output sensor names, in the order of [`Plant::outputs`].
    pub fn output_names(&self) -> &[String] {
        &self.outputs
    }

    /// The simulation it steps (dynamics, scenario, highest frequency).
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// Time of the current state, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The current state vector (layout: [`super`] module docs).
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// The held value of input `i` (N or N m).
    pub fn input(&self, i: usize) -> Option<f64> {
        self.ports.held.borrow().get(i).copied()
    }

    /// Hold input `i` at `value` (N, N m, or rad/s for a
    /// `hinge_rate_command:NAME`) from now on. A new hinge rate before the
    /// first step sets the initial rate; after it, the hinge's rate jumps
    /// now and the other velocities with it, the spacecraft's momentum
    /// conserved (an impulsive drive torque; [`Simulation::run_with`] does
    /// the same at a sampled controller's samples). Errors: an index past
    /// the inputs, a value that is not finite.
    pub fn set_input(&mut self, i: usize, value: f64) -> Result<()> {
        let name = self.inputs.get(i).ok_or_else(|| {
            Error::invalid(
                "plant input",
                format!("index {i}: the plant has {} inputs", self.inputs.len()),
            )
        })?;
        if !value.is_finite() {
            return Err(Error::invalid(
                format!("input `{name}`"),
                format!("value {value}: expected a finite number"),
            ));
        }
        self.ports.held.borrow_mut()[i] = value;
        if matches!(
            self.ports.wiring.actuators[i],
            super::Actuator::HingeRate(_)
        ) {
            self.sim
                .apply_rate_commands(&self.ports, self.t, &mut self.y, !self.stepped)?;
        }
        Ok(())
    }

    /// Integrate from `t` to `t + h` s with the held inputs (`t` must be
    /// the current time [`Plant::time`] within `1e-9 max(1, |t|)` s; it is
    /// taken as given so that the host's clock stays exact). On an error the
    /// state is the one before the step.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<Stats> {
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::invalid(
                "communication step",
                format!("{h} s: expected a finite step > 0"),
            ));
        }
        if !t.is_finite() || (t - self.t).abs() > 1e-9 * self.t.abs().max(1.0) {
            return Err(Error::invalid(
                "communication point",
                format!("t = {t} s, but the plant is at t = {} s", self.t),
            ));
        }
        let mut sys = Rhs::new(&self.sim);
        sys.control = Some(&self.ports);
        let t1 = t + h;
        let mut end = None;
        let stats = integrate_with(
            &mut sys,
            self.sim.scenario.method,
            &self.y,
            t,
            t1,
            h,
            &mut |tk, y| {
                if tk >= t1 {
                    end = Some(y.to_vec());
                }
                Ok(Flow::Continue)
            },
        )?;
        let y =
            end.ok_or_else(|| Error::numerical("plant step", format!("no state at t = {t1} s")))?;
        self.y = y;
        self.t = t1;
        self.stepped = true;
        Ok(stats)
    }

    /// The outputs at the current state with the held inputs, in the order
    /// of [`Plant::output_names`] (units of the sensor names: rad, rad/s,
    /// m, m/s, m/s^2).
    pub fn outputs(&self) -> Result<Vec<f64>> {
        let mut out = vec![0.0; self.outputs.len()];
        self.outputs_into(&mut out)?;
        Ok(out)
    }

    /// [`Plant::outputs`] into `out` (one value per output).
    pub fn outputs_into(&self, out: &mut [f64]) -> Result<()> {
        let sim = &self.sim;
        let lp = &self.ports;
        let mut w = sim.work();
        sim.forces(self.t, &self.y, &mut w, Some(lp))?;
        let nudot = if lp.wiring.needs_acceleration {
            Some(sim.nudot(&mut w)?)
        } else {
            None
        };
        sim.read_sensors(
            &self.y,
            &w.nu,
            &w.theta,
            nudot.as_deref(),
            &lp.wiring.sensors,
            out,
        );
        Ok(())
    }

    /// Back to the initial state at `t = 0` with the inputs of
    /// [`Plant::new`] (zero; a commanded hinge at its initial rate).
    pub fn reset(&mut self) {
        self.y = self.sim.initial_state().to_vec();
        self.t = 0.0;
        self.stepped = false;
        self.ports.held.borrow_mut().clone_from(&self.held0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{FnController, Integrator, Sample};
    use crate::workflow::Study;
    use std::path::Path;

    fn study(name: &str) -> Study {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples")
            .join(name)
            .join("model.toml");
        Study::load(&p).unwrap()
    }

    /// A piecewise-constant command: a different level per step.
    fn level(k: usize, i: usize) -> f64 {
        [0.3, -0.2, 0.5, 0.0, -0.4][(k + 2 * i) % 5]
    }

    /// Stepping the plant with held inputs gives, bit for bit with rk4, the
    /// run of the same scenario under a controller sampled every step that
    /// commands the same levels (the zero-order hold of the run loop).
    #[test]
    fn plant_steps_equal_a_sampled_run() {
        // dasfa2: array_py is a driven hinge turning at its model rate
        for (model, h) in [("dasfa2", 0.01), ("dasfa2", 0.005)] {
            let st = study(model);
            let asm = st.assembler();
            let mut sc = Scenario::new(0.2);
            sc.method = Integrator::Rk4 { step: 0.001 };
            sc.log_interval = h;
            sc.initial.rate = nalgebra::Vector3::new(0.001, -0.002, 0.003);
            let inputs: Vec<String> = ["torque_x", "torque_z", "force_y"]
                .map(String::from)
                .to_vec();
            let outputs: Vec<String> =
                ["q_w", "q_x", "q_y", "q_z", "omega_x", "omega_y", "omega_z"]
                    .map(String::from)
                    .to_vec();
            let mut plant = Plant::new(asm, &sc, &inputs, &outputs).unwrap();
            let n = (sc.duration / h).round() as usize;
            let mut got = vec![plant.outputs().unwrap()];
            for k in 0..n {
                for i in 0..inputs.len() {
                    plant.set_input(i, level(k, i)).unwrap();
                }
                plant.do_step(k as f64 * h, h).unwrap();
                got.push(plant.outputs().unwrap());
            }
            let mut sim = Simulation::new(asm, &sc).unwrap();
            let names: Vec<&str> = inputs.iter().map(|s| s.as_str()).collect();
            let ctl = FnController::new(&[], &names, Some(h), move |t, _s, a| {
                let k = (t / h).round() as usize;
                for (i, ai) in a.iter_mut().enumerate() {
                    *ai = level(k, i);
                }
                Ok(())
            });
            let lp = ControlLoop::new(asm, &sim, Box::new(ctl)).unwrap();
            let mut samples: Vec<Sample> = Vec::new();
            sim.run_with(&mut samples, &mut |_, _| {}, Some(lp))
                .unwrap();
            assert_eq!(samples.len(), got.len(), "{model}");
            for (s, g) in samples.iter().zip(&got) {
                let want: Vec<f64> = s.quaternion.iter().chain(&s.omega).copied().collect();
                for (a, b) in want.iter().zip(g) {
                    assert!((a - b).abs() <= 1e-12, "{model} t = {}: {a} vs {b}", s.t);
                }
            }
        }
    }

    /// A driven hinge under `hinge_rate_command:NAME`: its angle is the
    /// integral of the held rates (exact), the spacecraft's linear and
    /// angular momentum stay what they were at every rate change (no
    /// external force: the drive torque is internal), and the plant stepped
    /// with the same rates gives the sampled run bit for bit with rk4.
    #[test]
    fn hinge_rate_commands_integrate_the_angle_and_conserve_momentum() {
        let st = study("dasfa2");
        let asm = st.assembler();
        let h = 0.05;
        let rates = [0.02, -0.03, 0.0, 0.05];
        let rate_at = move |t: f64| rates[((t / h).round() as usize / 2) % rates.len()];
        let mut sc = Scenario::new(0.8);
        sc.method = Integrator::Rk4 { step: 0.001 };
        sc.log_interval = h;
        sc.initial.rate = nalgebra::Vector3::new(0.001, -0.002, 0.003);
        let mut sim = Simulation::new(asm, &sc).unwrap();
        let theta0 = sim.initial_state()[sim.driven[0].1 + 1];
        let names = ["hinge_rate_command:array_py"];
        let ctl = FnController::new(&[], &names, Some(h), move |t, _s, a| {
            a[0] = rate_at(t);
            Ok(())
        });
        let lp = ControlLoop::new(asm, &sim, Box::new(ctl)).unwrap();
        let mut samples: Vec<Sample> = Vec::new();
        sim.run_with(&mut samples, &mut |_, _| {}, Some(lp))
            .unwrap();
        let (h0, p0) = (samples[0].angular_momentum_n, samples[0].momentum_n);
        let hn = h0.iter().map(|x| x * x).sum::<f64>().sqrt();
        let mut theta = theta0;
        for (k, s) in samples.iter().enumerate() {
            let (_, angle, rate, _, _) = &s.hinges[0];
            assert!(
                (angle - theta).abs() < 1e-12,
                "t = {}: {angle} vs {theta}",
                s.t
            );
            assert_eq!(*rate, rate_at(s.t), "t = {}", s.t);
            for a in 0..3 {
                let dh = (s.angular_momentum_n[a] - h0[a]).abs();
                assert!(
                    dh <= 1e-9 * hn,
                    "t = {}: angular momentum {a} moved by {dh:e}",
                    s.t
                );
                let dp = (s.momentum_n[a] - p0[a]).abs();
                assert!(dp <= 1e-9, "t = {}: momentum {a} moved by {dp:e}", s.t);
            }
            if k + 1 < samples.len() {
                theta += rate_at(s.t) * h;
            }
        }
        // the body reacted to the rate change at t = 0.1 s (momentum
        // exchange): against a run at the first rate throughout, its rate
        // differs at once by far more than the integration's rounding
        let mut steady = Simulation::new(asm, &sc).unwrap();
        let ctl = FnController::new(&[], &names, Some(h), move |_, _s, a| {
            a[0] = rates[0];
            Ok(())
        });
        let lp = ControlLoop::new(asm, &steady, Box::new(ctl)).unwrap();
        let mut same: Vec<Sample> = Vec::new();
        steady
            .run_with(&mut same, &mut |_, _| {}, Some(lp))
            .unwrap();
        assert_eq!(same[1].omega, samples[1].omega);
        let jump = (0..3)
            .map(|a| (samples[2].omega[a] - same[2].omega[a]).abs())
            .fold(0.0, f64::max);
        assert!(
            jump > 1e-7,
            "the body rate did not react to the rate change: {jump:e}"
        );

        // the plant stepped with the same held rates: the same states
        let mut plant = Plant::new(
            asm,
            &sc,
            &[names[0].to_string()],
            &["omega_x", "omega_y", "omega_z", "hinge_angle:array_py"].map(String::from),
        )
        .unwrap();
        for (k, s) in samples.iter().enumerate() {
            // a new rate set at t is in the outputs at t (the jump is now;
            // the run samples its controller at the last output too)
            let last = k + 1 == samples.len();
            plant.set_input(0, rate_at(s.t)).unwrap();
            let got = plant.outputs().unwrap();
            let want = [s.omega[0], s.omega[1], s.omega[2], s.hinges[0].1];
            for (a, b) in want.iter().zip(&got) {
                assert!((a - b).abs() <= 1e-12, "t = {}: {a} vs {b}", s.t);
            }
            if !last {
                plant.do_step(s.t, h).unwrap();
            }
        }

        // errors: not a driven hinge, a continuous controller, a profile too
        let e = Plant::new(asm, &sc, &["hinge_rate_command:array_my".into()], &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a driven hinge"), "{e}");
        let cont = FnController::new(&[], &names, None, |_, _, a| {
            a[0] = 0.0;
            Ok(())
        });
        let e = ControlLoop::new(asm, &sim, Box::new(cont))
            .unwrap_err()
            .to_string();
        assert!(e.contains("sampled controller"), "{e}");
        let mut sp = sc.clone();
        sp.hinges.insert(
            "array_py".into(),
            crate::sim::HingeProfile::Rate {
                theta0: 0.0,
                rate: 0.01,
            },
        );
        let e = Plant::new(asm, &sp, &[names[0].to_string()], &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("profile"), "{e}");
    }

    #[test]
    fn plant_reset_and_bad_values() {
        let st = study("dasfa2");
        let mut sc = Scenario::new(1.0);
        sc.method = Integrator::Rk4 { step: 0.002 };
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let mut p = Plant::new(
            st.assembler(),
            &sc,
            &names(&["torque_z"]),
            &names(&["omega_z", "hinge_angle:array_py"]),
        )
        .unwrap();
        let y0 = p.state().to_vec();
        p.set_input(0, 1.0).unwrap();
        p.do_step(0.0, 0.1).unwrap();
        assert!(p.outputs().unwrap()[0] > 0.0);
        let e = p.set_input(0, f64::NAN).unwrap_err().to_string();
        assert!(e.contains("torque_z") && e.contains("finite"), "{e}");
        assert!(p.set_input(3, 1.0).is_err());
        let e = p.do_step(0.0, 0.1).unwrap_err().to_string();
        assert!(e.contains("plant is at t = 0.1"), "{e}");
        assert!(p.do_step(0.1, -1.0).is_err());
        p.reset();
        assert_eq!(p.state(), &y0[..]);
        assert_eq!(p.input(0), Some(0.0));
        let e = Plant::new(st.assembler(), &sc, &names(&["torque_q"]), &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("torque_q"), "{e}");
        let e = Plant::new(st.assembler(), &sc, &[], &names(&["omega_w"]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("omega_w"), "{e}");
    }
}
