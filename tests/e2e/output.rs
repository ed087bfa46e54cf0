//! Outputs: a simulation stopped by its cancel flag (Ctrl-C in the CLI)
//! gives the samples of an uninterrupted run up to the stop, and its log is
//! complete and reads back through the core's reader.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use dasfa_core::assembly::Assembler;
use dasfa_core::io::mcap_log::{read_log, LogColumn};
use dasfa_core::sim::{
    HingeProfile, Integrator, McapSink, RunEnd, RunStatus, Sample, Scenario, Simulation, Sink,
};
use dasfa_tests::spacecraft::two_body_paddle;

fn paddle_scenario() -> Scenario {
    let mut s = Scenario::new(12.0);
    s.log_interval = 0.25;
    s.method = Integrator::Rk4 { step: 0.01 };
    s.hinges.insert(
        "paddle".into(),
        HingeProfile::Slew {
            theta0: 0.0,
            angle: 90f64.to_radians(),
            start: 1.0,
            duration: 10.0,
        },
    );
    s
}

/// Sends samples on, and raises `flag` after `after` of them.
struct RaiseAfter<'a> {
    out: &'a mut dyn Sink,
    flag: Arc<AtomicBool>,
    after: usize,
}

impl Sink for RaiseAfter<'_> {
    fn sample(&mut self, s: &Sample) -> dasfa_core::Result<()> {
        self.out.sample(s)?;
        self.after -= 1;
        if self.after == 0 {
            self.flag.store(true, Ordering::Relaxed);
        }
        Ok(())
    }
}

#[test]
fn a_cancelled_run_stops_at_a_sample_with_the_numerics_of_a_full_run() {
    let sc = two_body_paddle();
    let asm = Assembler::new(&sc).unwrap();
    let scen = paddle_scenario();
    let mut full: Vec<Sample> = Vec::new();
    Simulation::new(&asm, &scen)
        .unwrap()
        .run(&mut full, &mut |_, _| {})
        .unwrap();
    assert_eq!(full.len(), 49);
    let flag = Arc::new(AtomicBool::new(false));
    let mut cut: Vec<Sample> = Vec::new();
    let mut sink = RaiseAfter {
        out: &mut cut,
        flag: flag.clone(),
        after: 20,
    };
    let (stats, end) = Simulation::new(&asm, &scen)
        .unwrap()
        .run_cancellable(&mut sink, &mut |_, _| {}, &flag)
        .unwrap();
    assert_eq!(end, RunEnd::Cancelled { t: full[19].t });
    assert_eq!(cut.len(), 20);
    assert!(stats.steps > 0 && stats.steps < 1200, "{}", stats.steps);
    for (a, b) in cut.iter().zip(&full) {
        assert_eq!(a.t, b.t);
        assert_eq!(a.quaternion, b.quaternion, "t = {}", a.t);
        assert_eq!(a.omega, b.omega, "t = {}", a.t);
        assert_eq!(a.hinges[0].1, b.hinges[0].1, "t = {}", a.t);
    }
    // an unset flag: the whole run
    let never = AtomicBool::new(false);
    let mut again: Vec<Sample> = Vec::new();
    let (_, end) = Simulation::new(&asm, &scen)
        .unwrap()
        .run_cancellable(&mut again, &mut |_, _| {}, &never)
        .unwrap();
    assert_eq!(end, RunEnd::Completed);
    assert_eq!(again.len(), full.len());
    assert_eq!(again[48].omega, full[48].omega);
}

#[test]
fn an_interrupted_log_is_complete_and_reads_back_in_rust() {
    let sc = two_body_paddle();
    let asm = Assembler::new(&sc).unwrap();
    let scen = paddle_scenario();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let mut log = McapSink::create(&path, BTreeMap::new()).unwrap();
    let flag = Arc::new(AtomicBool::new(false));
    let mut sink = RaiseAfter {
        out: &mut log,
        flag: flag.clone(),
        after: 8,
    };
    let (_, end) = Simulation::new(&asm, &scen)
        .unwrap()
        .run_cancellable(&mut sink, &mut |_, _| {}, &flag)
        .unwrap();
    let RunEnd::Cancelled { t } = end else {
        panic!("{end:?}")
    };
    log.close(
        &RunStatus::Interrupted(format!("interrupted at t = {t} s")),
        BTreeMap::new(),
    )
    .unwrap();
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["run.mcap"]);
    let back = read_log(&path).unwrap();
    assert_eq!(back.topics["/attitude"]["t"].rows(), 8);
    assert_eq!(back.topics["/attitude"]["t"].numbers().unwrap()[7], t);
    assert_eq!(
        back.topics["/status"]["level"],
        LogColumn::Text(vec!["interrupted".into()])
    );
    assert_eq!(back.meta("result", "status"), Some("interrupted"));
}
