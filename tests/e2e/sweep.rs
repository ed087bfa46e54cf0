//! Sweeps (issue 15): reproducible draws, distribution moments, the
//! perturbations against analytical results, resume, chunking and job
//! independence, error placement, failing cases.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use dasfa_core::io::parquet::{read_table, Table, Value};
use dasfa_core::sweep::draw::draw;
use dasfa_core::sweep::{
    Distribution, LognormalSpec, NormalSpec, Plan, SweepSource, SweepSpec, TruncatedNormalSpec,
    UniformSpec,
};
use dasfa_core::workflow::Study;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples")
}

fn study(name: &str) -> Study {
    Study::load(&examples().join(name).join("model.toml")).unwrap()
}

fn spec(text: &str) -> SweepSpec {
    SweepSpec::parse(text, Path::new("sweep.toml")).unwrap().0
}

const MC: &str = r#"
angles = { array_py = "0:180:90" }
cases = 4
seed = 7
outputs = ["modes", "linear"]
n_frequencies = 6
[[perturb]]
target = "frequency"
component = "array_py"
normal = { mean = 1.0, std = 0.05 }
[[perturb]]
target = "damping"
component = "truss_module"
mode = 1
lognormal = { median = 1.0, factor = 2.0 }
[[perturb]]
target = "core_mass"
uniform = { low = 0.9, high = 1.1 }
[[perturb]]
target = "core_center_of_mass"
axis = "y"
apply = "add"
truncated_normal = { mean = 0.0, std = 0.01, low = -0.01, high = 0.02 }
"#;

#[test]
fn draws_depend_only_on_seed_and_draw_index() {
    let s = study("dasfa2");
    let a = Plan::new(&s, spec(MC), &SweepSource::memory()).unwrap();
    let mut other = spec(MC);
    other.chunk = Some(1);
    let b = Plan::new(&s, other, &SweepSource::memory()).unwrap();
    assert_eq!(a.n_cases(), 12);
    // any subset, in any order, gives the same values
    for k in [11, 3, 0, 7] {
        assert_eq!(a.case(k).unwrap(), b.case(k).unwrap());
    }
    // common random numbers: grid point 0 and 2 see the same draws
    let (c1, c9) = (a.case(1).unwrap(), a.case(9).unwrap());
    assert_eq!(c1.draw, 1);
    assert_eq!(c9.draw, 1);
    assert_eq!(c1.values, c9.values);
    assert_eq!(c9.grid_index, vec![2]);
    assert!((c9.angles[0] - 180f64.to_radians()).abs() < 1e-15);
    // distinct draws differ; another seed changes them
    assert_ne!(a.case(0).unwrap().values, a.case(1).unwrap().values);
    let mut seeded = spec(MC);
    seeded.seed = 8;
    let c = Plan::new(&s, seeded, &SweepSource::memory()).unwrap();
    assert_ne!(c.case(1).unwrap().values, c1.values);
    // a parameter added at the end leaves the others' draws as they were
    let mut more = spec(MC);
    more.perturb.push(more.perturb[0].clone());
    more.perturb[4].name = Some("again".into());
    let d = Plan::new(&s, more, &SweepSource::memory()).unwrap();
    assert_eq!(
        d.case(5).unwrap().values[..4],
        a.case(5).unwrap().values[..]
    );
}

/// Mean and standard deviation of `n` draws.
fn moments(dist: &Distribution, n: u64) -> (Vec<f64>, f64, f64) {
    let x: Vec<f64> = (0..n).map(|d| draw(dist, 99, d, 0).unwrap()).collect();
    let m = x.iter().sum::<f64>() / n as f64;
    let v = x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (n - 1) as f64;
    (x, m, v.sqrt())
}

#[test]
fn distribution_moments_within_statistical_bounds() {
    let n = 20_000u64;
    let sq = (n as f64).sqrt();
    // uniform on [2, 5): mean 3.5, std 3 / sqrt(12)
    let (x, m, s) = moments(
        &Distribution::Uniform(UniformSpec {
            low: 2.0,
            high: 5.0,
        }),
        n,
    );
    let sd = 3.0 / 12f64.sqrt();
    assert!((m - 3.5).abs() < 4.0 * sd / sq, "{m}");
    assert!(
        (s - sd).abs() < 4.0 * sd / (2.0 * n as f64).sqrt() * 2.0,
        "{s}"
    );
    assert!(x.iter().all(|v| (2.0..5.0).contains(v)));
    // normal
    let (_, m, s) = moments(
        &Distribution::Normal(NormalSpec {
            mean: -1.0,
            std: 0.3,
        }),
        n,
    );
    assert!((m + 1.0).abs() < 4.0 * 0.3 / sq, "{m}");
    // the sample std of a normal has std sigma / sqrt(2 (n - 1))
    assert!(
        (s - 0.3).abs() < 4.0 * 0.3 / (2.0 * (n - 1) as f64).sqrt(),
        "{s}"
    );
    // lognormal: half below the median, 68.27 % within [median / f, median * f]
    let (x, _, _) = moments(
        &Distribution::Lognormal(LognormalSpec {
            median: 2.0,
            factor: 1.5,
        }),
        n,
    );
    let below = x.iter().filter(|v| **v < 2.0).count() as f64 / n as f64;
    assert!((below - 0.5).abs() < 4.0 * 0.5 / sq, "{below}");
    let p = 0.682_689_492_137_085_9; // erf(1 / sqrt 2)
    let inside = x.iter().filter(|v| (2.0 / 1.5..=3.0).contains(*v)).count() as f64 / n as f64;
    assert!(
        (inside - p).abs() < 4.0 * (p * (1.0 - p)).sqrt() / sq,
        "{inside}"
    );
    assert!(x.iter().all(|v| *v > 0.0));
    // truncated to mean +- 1 sigma: mean 0 by symmetry, variance
    // sigma^2 (1 - 2 phi(1) / (2 Phi(1) - 1))
    let (x, m, s) = moments(
        &Distribution::TruncatedNormal(TruncatedNormalSpec {
            mean: 10.0,
            std: 2.0,
            low: 8.0,
            high: 12.0,
        }),
        n,
    );
    assert!(x.iter().all(|v| (8.0..=12.0).contains(v)));
    let phi1 = 0.241_970_724_519_143_37;
    let sd = 2.0 * (1.0 - 2.0 * phi1 / p).sqrt();
    assert!((m - 10.0).abs() < 4.0 * sd / sq, "{m}");
    assert!((s - sd).abs() < 0.02 * sd, "{s} vs {sd}");
    // values cycle with the draw index
    let v = Distribution::Values(vec![1.0, 2.0, 3.0]);
    let got: Vec<f64> = (0..5).map(|d| draw(&v, 1, d, 0).unwrap()).collect();
    assert_eq!(got, [1.0, 2.0, 3.0, 1.0, 2.0]);
}

#[test]
fn frequency_scale_scales_the_component_frequencies_exactly() {
    let s = study("dasfa1");
    let text = r#"
[[perturb]]
target = "frequency"
component = "array_py"
values = [1.1]
"#;
    let p = Plan::new(&s, spec(text), &SweepSource::memory()).unwrap();
    let st = p.case_study(&p.case(0).unwrap()).unwrap();
    let base = &s.assembler().appendages[0].omega;
    let got = &st.assembler().appendages[0].omega;
    for (a, b) in base.iter().zip(got) {
        assert_eq!(*b, a * 1.1);
    }
    // the other components and the mass invariants are untouched
    assert_eq!(
        st.assembler().appendages[1].omega,
        s.assembler().appendages[1].omega
    );
    assert_eq!(
        st.assembler().appendages[0].L,
        s.assembler().appendages[0].L
    );
    // on a very heavy core the appendages decouple: the system's elastic
    // frequencies are the union of the components' cantilever frequencies,
    // array_py's times 1.1
    let heavy = format!(
        "{text}\n[[perturb]]\ntarget = \"core_mass\"\nvalues = [1e9]\n[[perturb]]\ntarget = \"core_inertia\"\nvalues = [1e9]\n"
    );
    let p = Plan::new(&s, spec(&heavy), &SweepSource::memory()).unwrap();
    let r = p.run_case(0).unwrap();
    assert_eq!(r.status, Ok(()));
    let f = &r
        .arrays
        .iter()
        .find(|a| a.name == "frequencies_hz")
        .unwrap()
        .values;
    let mut expect: Vec<f64> = Vec::new();
    for (i, inv) in s.assembler().appendages.iter().enumerate() {
        let sc = if i == 0 { 1.1 } else { 1.0 };
        expect.extend(
            inv.omega
                .iter()
                .map(|w| sc * w / (2.0 * std::f64::consts::PI)),
        );
    }
    expect.sort_by(f64::total_cmp);
    let elastic: Vec<f64> = f.iter().copied().filter(|x| *x > 0.0).collect();
    assert_eq!(elastic.len(), expect.len());
    for (a, b) in elastic.iter().zip(&expect) {
        assert!((a - b).abs() < 1e-5 * b, "{a} vs {b}");
    }
}

#[test]
fn core_mass_offset_changes_the_rigid_mass_block_by_exactly_that() {
    let s = study("dasfa2");
    let p = Plan::new(
        &s,
        spec("[[perturb]]\ntarget = \"core_mass\"\napply = \"add\"\nvalues = [100.0]\n"),
        &SweepSource::memory(),
    )
    .unwrap();
    let st = p.case_study(&p.case(0).unwrap()).unwrap();
    let angles = s.spacecraft().default_angles();
    let (m0, m1) = (
        s.at_angles(&angles).unwrap(),
        st.at_angles(&angles).unwrap(),
    );
    // docs/theory.md section 3: the v-v block of M is (m_b + sum m_i) I
    for i in 0..3 {
        for j in 0..3 {
            let d = m1.mass_matrix[(i, j)] - m0.mass_matrix[(i, j)];
            let want = if i == j { 100.0 } else { 0.0 };
            assert!((d - want).abs() < 1e-9 * m0.total_mass, "{i}{j}: {d}");
        }
    }
    assert!((m1.total_mass - m0.total_mass - 100.0).abs() < 1e-9);
    assert_eq!(st.spacecraft().core.mass, s.spacecraft().core.mass + 100.0);
}

/// Every part of `dir`'s `sub` table, rows sorted by case (then name).
fn all_rows(dir: &Path, sub: &str) -> Table {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir.join(sub))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    paths.sort();
    let mut out: Option<Table> = None;
    for p in paths {
        let t = read_table(&p).unwrap();
        match &mut out {
            None => out = Some(t),
            Some(o) => {
                assert_eq!(o.columns, t.columns);
                o.rows.extend(t.rows);
            }
        }
    }
    let mut t = out.unwrap();
    let key = |r: &Vec<Value>| (r[0].as_int().unwrap(), format!("{:?}", r[1]));
    t.rows.sort_by_key(key);
    t
}

/// Bit-for-bit equality (NaN equal to NaN).
fn same(a: &Table, b: &Table) {
    assert_eq!(a.columns, b.columns);
    assert_eq!(a.rows.len(), b.rows.len());
    for (x, y) in a.rows.iter().zip(&b.rows) {
        for (u, v) in x.iter().zip(y) {
            match (u, v) {
                (Value::Double(p), Value::Double(q)) => assert_eq!(p.to_bits(), q.to_bits()),
                (Value::List(p), Value::List(q)) => {
                    assert_eq!(p.len(), q.len());
                    for (s, t) in p.iter().zip(q) {
                        assert_eq!(s.to_bits(), t.to_bits());
                    }
                }
                _ => assert_eq!(u, v),
            }
        }
    }
}

fn run(plan: &Plan, dir: &Path, jobs: usize) -> usize {
    let computed = AtomicUsize::new(0);
    plan.run(
        dir,
        jobs,
        false,
        &|d| {
            if !d.skipped {
                computed.fetch_add(1, Ordering::Relaxed);
            }
        },
        &AtomicBool::new(false),
    )
    .unwrap();
    computed.into_inner()
}

#[test]
fn tables_do_not_depend_on_chunking_or_jobs_and_resume_recomputes_only_missing_chunks() {
    let s = study("dasfa2");
    let tmp = tempfile::tempdir().unwrap();
    let mut a = spec(MC);
    a.chunk = Some(3);
    let mut b = spec(MC);
    b.chunk = Some(7);
    let (pa, pb) = (
        Plan::new(&s, a, &SweepSource::memory()).unwrap(),
        Plan::new(&s, b, &SweepSource::memory()).unwrap(),
    );
    let (da, db) = (tmp.path().join("a"), tmp.path().join("b"));
    assert_eq!(run(&pa, &da, 2), 4);
    assert_eq!(run(&pb, &db, 1), 2);
    let (ca, cb) = (all_rows(&da, "cases"), all_rows(&db, "cases"));
    same(&ca, &cb);
    same(&all_rows(&da, "arrays"), &all_rows(&db, "arrays"));
    assert_eq!(ca.rows.len(), 12);
    // the table holds what the plan says: case k's draws and angles
    let col = |n: &str| ca.column(n).unwrap();
    let c5 = pa.case(5).unwrap();
    assert_eq!(ca.rows[5][col("case")], Value::Int(5));
    assert_eq!(
        ca.rows[5][col("frequency.array_py")],
        Value::Double(*c5.values[0].as_ref().unwrap())
    );
    assert_eq!(ca.rows[5][col("angle_deg.array_py")], Value::Double(90.0));
    assert_eq!(ca.rows[5][col("status")], Value::Text("ok".into()));
    let f1 = ca.rows[5][col("f1_hz")].as_f64().unwrap();
    let direct = pa.run_case(5).unwrap();
    assert_eq!(f1, direct.scalars[0]);
    // resume: only the chunk whose files were removed is recomputed
    std::fs::remove_file(da.join("cases/part-00001.parquet")).unwrap();
    assert_eq!(run(&pa, &da, 2), 1);
    same(&all_rows(&da, "cases"), &ca);
    assert_eq!(run(&pa, &da, 2), 0);
    // another sweep in the same directory: an error naming sweep.json
    let e = pb
        .run(&da, 1, false, &|_| {}, &AtomicBool::new(false))
        .unwrap_err()
        .to_string();
    assert!(e.contains("sweep.json") && e.contains("--force"), "{e}");
    pb.run(&da, 1, true, &|_| {}, &AtomicBool::new(false))
        .unwrap();
    same(&all_rows(&da, "cases"), &cb);
}

#[test]
fn a_failing_case_is_recorded_and_the_sweep_goes_on() {
    let s = study("dasfa2");
    let text = "cases = 3\n[[perturb]]\ntarget = \"core_inertia\"\naxis = \"xx\"\napply = \"add\"\nvalues = [0.0, -1e6, 5.0]\n";
    let p = Plan::new(&s, spec(text), &SweepSource::memory()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let sum = p
        .run(tmp.path(), 1, false, &|_| {}, &AtomicBool::new(false))
        .unwrap();
    assert_eq!((sum.cases, sum.failed), (3, 1));
    let t = all_rows(tmp.path(), "cases");
    let st = t.column("status").unwrap();
    assert_eq!(t.rows[0][st], Value::Text("ok".into()));
    assert_eq!(t.rows[2][st], Value::Text("ok".into()));
    let msg = t.rows[1][st].as_str().unwrap();
    assert!(
        msg.contains("core_inertia.xx") && msg.contains("not positive definite"),
        "{msg}"
    );
    assert!(t.rows[1][t.column("f1_hz").unwrap()]
        .as_f64()
        .unwrap()
        .is_nan());
}

#[test]
fn bad_sweep_keys_name_the_file_and_line() {
    let text = "cases = 2\n\n[[perturb]]\ntarget = \"frequency\"\ncomponent = \"array_py\"\nnormal = { mean = 1.0, sdt = 0.1 }\n";
    let e = SweepSpec::parse(text, Path::new("sweep.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("sweep.toml: line 6: key `perturb[0].normal.sdt`"),
        "{e}"
    );
    // the same keys under [sweep]
    let e = SweepSpec::parse(
        &format!(
            "[sweep]\n{}",
            text.replace("[[perturb]]", "[[sweep.perturb]]")
        ),
        Path::new("s.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("s.toml: line 7: key `sweep.perturb[0].normal.sdt`"),
        "{e}"
    );
    // checks that need the model: its file and line too
    let (sp, origin) =
        SweepSpec::parse("cases = 2\n[[perturb]]\ntarget = \"frequency\"\ncomponent = \"array_px\"\nvalues = [1.0]\n", Path::new("sweep.toml"))
            .unwrap();
    let e = Plan::new(&study("dasfa2"), sp, &origin)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 4") && e.contains("array_px") && e.contains("array_py"),
        "{e}"
    );
    // a [sweep] table of model.toml: the model file and its line
    let dir = tempfile::tempdir().unwrap();
    for f in ["solar_array.json", "antenna.json", "truss_module.json"] {
        std::fs::copy(examples().join("dasfa2").join(f), dir.path().join(f)).unwrap();
    }
    let model = std::fs::read_to_string(examples().join("dasfa2/model.toml")).unwrap();
    let lines = model.lines().count();
    let path = dir.path().join("model.toml");
    std::fs::write(
        &path,
        format!("{model}\n[sweep]\ncases = 2\noutputz = [\"modes\"]\n"),
    )
    .unwrap();
    let e = Study::load(&path)
        .and_then(|s| {
            SweepSpec::from_table(s.sweep_table().unwrap(), &SweepSource::table_in(s.origin()))
        })
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!(
            "model.toml: line {}: key `sweep.outputz`",
            lines + 4
        )),
        "{e}"
    );
    // distributions checked
    let e = SweepSpec::parse(
        "[[perturb]]\ntarget = \"core_mass\"\nuniform = { low = 2.0, high = 1.0 }\n",
        Path::new("x.toml"),
    )
    .map_err(|e| e.to_string())
    .and_then(|(s, o)| Plan::new(&study("dasfa2"), s, &o).map_err(|e| e.to_string()))
    .unwrap_err();
    assert!(
        e.contains("perturb[0].uniform") && e.contains("low < high"),
        "{e}"
    );
}

/// The README slew cut to its first 12 s (the target starts turning at 5 s),
/// without the disturbance pulse, written beside a sweep file into `dir`.
fn short_slew(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(examples().join("dasfa2/slew.toml")).unwrap();
    let cut = text.split("[[input]]").next().unwrap();
    let cut = cut.replace("duration = 120.0", "duration = 12.0");
    assert!(cut.contains("duration = 12.0"));
    let p = dir.join("short_slew.toml");
    std::fs::write(&p, cut).unwrap();
    p
}

const CLOSED_LOOP: &str = r#"
cases = 2
outputs = ["closed_loop"]
scenario = "short_slew.toml"
metrics = { error_at_s = [6.0, 12.0], peak_nodes = ["acc@array_py:106"] }
[[perturb]]
target = "core_inertia"
values = [1.0, 4.0]
"#;

#[test]
fn closed_loop_metrics_per_case_without_logs_unless_asked() {
    let s = study("dasfa2");
    let tmp = tempfile::tempdir().unwrap();
    short_slew(tmp.path());
    let spec_path = tmp.path().join("sweep.toml");
    std::fs::write(&spec_path, CLOSED_LOOP).unwrap();
    let (sp, src) = SweepSpec::load(&spec_path).unwrap();
    let plan = Plan::new(&s, sp, &src).unwrap();
    let names = plan.scalar_names();
    assert_eq!(
        names,
        [
            "settling_time_s",
            "attitude_error_peak_deg",
            "attitude_error_final_deg",
            "attitude_error_deg@6s",
            "attitude_error_deg@12s",
            "control_torque_peak_x_nm",
            "control_torque_peak_y_nm",
            "control_torque_peak_z_nm",
            "control_torque_peak_norm_nm",
            "hinge_torque_peak_nm",
            "peak_norm:acc@array_py:106",
            "sim_steps",
            "sim_rhs_evaluations",
        ]
    );
    let out = tmp.path().join("out");
    run(&plan, &out, 2);
    assert!(!out.join("logs").exists(), "no log per case by default");
    let t = all_rows(&out, "cases");
    let col = |n: &str| t.column(n).unwrap();
    // each row holds the metrics of a direct run of the case's perturbed model
    for k in 0..2u64 {
        let case = plan.case(k).unwrap();
        let st = plan.case_study(&case).unwrap();
        let scen = dasfa_core::sim::load_scenario(&tmp.path().join("short_slew.toml")).unwrap();
        let mut setup = st.simulation(scen, Some(&case.angles)).unwrap();
        let spec = dasfa_core::sim::MetricsSpec {
            error_at_s: vec![6.0, 12.0],
            peak_nodes: vec!["acc@array_py:106".into()],
            ..Default::default()
        };
        let mut sink = dasfa_core::sim::MetricsSink::new(&spec, &setup).unwrap();
        st.simulate(
            &mut setup,
            None,
            &mut sink,
            &mut |_, _| {},
            &AtomicBool::new(false),
        )
        .unwrap();
        for (name, v) in sink.finish().columns() {
            let got = t.rows[k as usize][col(&name)].as_f64().unwrap();
            assert_eq!(got.to_bits(), v.to_bits(), "case {k} {name}: {got} vs {v}");
        }
    }
    // the PD gains are fixed: four times the core inertia tracks the turning
    // target with a larger lag, and the driven array's hinge torque is there
    let e = |k: usize, n: &str| t.rows[k][col(n)].as_f64().unwrap();
    let (e0, e1) = (
        e(0, "attitude_error_deg@12s"),
        e(1, "attitude_error_deg@12s"),
    );
    assert!(e1 > 1.05 * e0, "{e0} {e1}");
    assert!(e(0, "attitude_error_deg@12s") > 0.0);
    assert!(e(0, "hinge_torque_peak_nm") > 0.0);
    assert!(e(0, "peak_norm:acc@array_py:106") > 0.0);
    assert!(e(0, "sim_steps") > 10.0);
    // logs = true: one complete MCAP log per case, the same metrics
    std::fs::write(&spec_path, format!("logs = true\n{CLOSED_LOOP}")).unwrap();
    let (sp, src) = SweepSpec::load(&spec_path).unwrap();
    let logged = Plan::new(&s, sp, &src).unwrap();
    let out2 = tmp.path().join("out2");
    run(&logged, &out2, 1);
    for k in 0..2 {
        let log = Plan::log_path(&out2, k);
        let r = dasfa_core::io::mcap_log::read_log(&log).unwrap();
        assert_eq!(r.meta("result", "status"), Some("ok"), "{}", log.display());
        assert_eq!(r.meta("dasfa", "sweep_case"), Some(k.to_string().as_str()));
        assert!(r.topics.contains_key("/attitude"));
    }
    same(&all_rows(&out2, "cases"), &t);
    // a node the scenario does not log: an error at the key's line
    std::fs::write(
        &spec_path,
        CLOSED_LOOP.replace(
            "acc@array_py:106\"]",
            "acc@array_py:106\", \"acc@antenna:1\"]",
        ),
    )
    .unwrap();
    let (sp, src) = SweepSpec::load(&spec_path).unwrap();
    let e = Plan::new(&s, sp, &src).unwrap_err().to_string();
    assert!(
        e.contains("sweep.toml: line 5")
            && e.contains("peak_nodes[1]")
            && e.contains("acc@antenna:1"),
        "{e}"
    );
    // closed_loop without a scenario
    let (sp, src) =
        SweepSpec::parse("outputs = [\"modes\", \"closed_loop\"]\n", &spec_path).unwrap();
    let e = Plan::new(&s, sp, &src).unwrap_err().to_string();
    assert!(
        e.contains("line 1") && e.contains("outputs[1]") && e.contains("scenario"),
        "{e}"
    );
}

#[test]
fn results_do_not_depend_on_the_rayon_thread_count() {
    // faer's decompositions run on the calling rayon pool
    // (Par::rayon(0) = rayon::current_num_threads()): one chunk computed in
    // a pool of 1 and of 2 threads gives the same bytes
    let s = study("dasfa2");
    let mut sp = spec(MC);
    sp.outputs.push(dasfa_core::sweep::OutputKind::Reduced);
    let mut red = toml::Table::new();
    red.insert("method".into(), "balanced".into());
    red.insert("order".into(), 12.into());
    sp.reduction = Some(red);
    let plan = Plan::new(&s, sp, &SweepSource::memory()).unwrap();
    let bytes = |threads: usize| {
        let d = tempfile::tempdir().unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| plan.run_chunk(0, d.path())).unwrap();
        (
            std::fs::read(Plan::cases_path(d.path(), 0)).unwrap(),
            std::fs::read(Plan::arrays_path(d.path(), 0)).unwrap(),
        )
    };
    let (one, two) = (bytes(1), bytes(2));
    assert!(
        one == two,
        "the chunk's files differ between 1 and 2 rayon threads"
    );
    // the chunk did reduce: its cases are ok with a reduced order of 12
    let r = plan.run_case(0).unwrap();
    assert_eq!(r.status, Ok(()));
    let i = plan
        .scalar_names()
        .iter()
        .position(|n| n == "reduced_order")
        .unwrap();
    assert_eq!(r.scalars[i], 12.0);
    assert!(r
        .arrays
        .iter()
        .any(|a| a.name == "reduced.A" && a.rows == 12));
}

#[test]
fn the_generator_is_chacha20_as_specified() {
    // ChaCha20 with an all-zero key and nonce (seed 0, stream 0) starts with
    // the keystream 76 b8 e0 ad a0 f1 3d 90 (RFC 7539 appendix A.1, test
    // vector 1: key, nonce and block counter all zero): the
    // uniform draw is its first 64-bit little-endian word's top 53 bits
    // times 2^-53
    let u = Distribution::Uniform(UniformSpec {
        low: 0.0,
        high: 1.0,
    });
    let word = u64::from_le_bytes([0x76, 0xb8, 0xe0, 0xad, 0xa0, 0xf1, 0x3d, 0x90]);
    let want = (word >> 11) as f64 * 2f64.powi(-53);
    assert_eq!(draw(&u, 0, 0, 0).unwrap(), want);
    // the seed is the key's first 8 bytes: another seed, another stream
    assert_ne!(draw(&u, 1, 0, 0).unwrap(), want);
}

#[test]
fn a_plan_is_send_and_sync() {
    // what the local threads and a Dask worker's threads share
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Plan>();
}

#[test]
fn shards_share_the_chunks_without_overlap() {
    let s = study("dasfa2");
    let mut sp = spec(MC);
    sp.chunk = Some(2);
    let plan = Plan::new(&s, sp, &SweepSource::memory()).unwrap();
    assert_eq!(plan.n_chunks(), 6);
    let tmp = tempfile::tempdir().unwrap();
    let (d, whole) = (tmp.path().join("shards"), tmp.path().join("whole"));
    let no = AtomicBool::new(false);
    let mut computed = 0;
    for i in 0..3 {
        let sum = plan.run_shard(&d, (i, 3), 1, false, &|_| {}, &no).unwrap();
        assert_eq!((sum.chunks_run, sum.chunks_skipped, sum.cases), (2, 0, 4));
        computed += sum.chunks_run;
    }
    assert_eq!(computed, 6);
    run(&plan, &whole, 2);
    same(&all_rows(&d, "cases"), &all_rows(&whole, "cases"));
    // every chunk is there now: the whole run skips them all
    let sum = plan.run(&d, 2, false, &|_| {}, &no).unwrap();
    assert_eq!((sum.chunks_run, sum.chunks_skipped), (0, 6));
    assert!(plan.run_shard(&d, (3, 3), 1, false, &|_| {}, &no).is_err());
}

#[test]
fn arrays_selects_what_the_arrays_table_holds() {
    let s = study("dasfa2");
    let text = MC.replace(
        "n_frequencies = 6",
        "n_frequencies = 6\narrays = [\"frequencies_hz\", \"linear.B\"]",
    );
    let plan = Plan::new(&s, spec(&text), &SweepSource::memory()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    run(&plan, tmp.path(), 2);
    let t = all_rows(tmp.path(), "arrays");
    let name = t.column("name").unwrap();
    let mut names: Vec<&str> = t.rows.iter().map(|r| r[name].as_str().unwrap()).collect();
    names.dedup();
    assert_eq!(t.rows.len(), 24);
    assert!(
        names
            .iter()
            .all(|n| *n == "frequencies_hz" || *n == "linear.B"),
        "{names:?}"
    );
    // the scalars are there whatever the arrays
    let full = Plan::new(&s, spec(MC), &SweepSource::memory()).unwrap();
    assert_eq!(
        plan.run_case(3).unwrap().scalars,
        full.run_case(3).unwrap().scalars
    );
    // a name no output gives: an error at its line
    let (sp, src) = SweepSpec::parse(
        "outputs = [\"modes\"]\narrays = [\"linear.A\"]\n",
        Path::new("sweep.toml"),
    )
    .unwrap();
    let e = Plan::new(&s, sp, &src).unwrap_err().to_string();
    assert!(
        e.contains("line 2") && e.contains("arrays[0]") && e.contains("frequencies_hz"),
        "{e}"
    );
}
