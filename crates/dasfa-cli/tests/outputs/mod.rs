//! A failure never destroys good output, and is found before the work
//! (issue 10): regression tests run on the real binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn dasfa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dasfa"))
}

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn model() -> PathBuf {
    examples().join("dasfa2/model.toml")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Whether `text` (miette's framed, wrapped message) says `want`: compared
/// without miette's frame (`×`, `│`) and without any whitespace, as the
/// wrapping may break a line inside a path.
fn has(text: &str, want: &str) -> bool {
    let squash = |s: &str| -> String {
        s.chars()
            .filter(|c| !c.is_whitespace() && *c != '×' && *c != '│')
            .collect()
    };
    squash(text).contains(&squash(want))
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn linearize(out: &Path, extra: &[&str]) -> Output {
    dasfa()
        .arg("linearize")
        .arg(model())
        .args(["--quiet", "--bode-range", "0.01,10,20"])
        .args(extra)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

/// Seen: a failed `--angle array_py=80 --bode torque_z:nonsense` replaced
/// the good 30-degree linear.json and linear.mat. Now the bad channel is
/// found before anything is written and the previous results stay.
#[test]
fn a_failed_linearize_keeps_the_previous_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = linearize(
        &out,
        &["--angle", "array_py=30", "--bode", "torque_z:attitude_z"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let files = ["bode.csv", "linear.json", "linear.mat"];
    assert_eq!(names_in(&out), files);
    let before: Vec<Vec<u8>> = files
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    let o = linearize(
        &out,
        &["--angle", "array_py=80", "--bode", "torque_z:nonsense"],
    );
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        has(&e, "--bode `torque_z:nonsense`: `nonsense` is not an output of this linear model (add it with --output); outputs: attitude_x, attitude_y, attitude_z, rate_x"),
        "{e}"
    );
    assert_eq!(names_in(&out), files, "no temporary file remains");
    for (f, b) in files.iter().zip(&before) {
        assert_eq!(&std::fs::read(out.join(f)).unwrap(), b, "{f} changed");
    }
    // a bad --bode-range is found before the work (a usage error, exit 2):
    // no output directory appears
    let fresh = dir.path().join("fresh");
    let o = linearize(
        &fresh,
        &["--bode", "torque_z:attitude_z", "--bode-range", "10,1,5"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(has(&stderr(&o), "`10,1,5`: expected FMIN,FMAX,N"));
    assert!(!fresh.exists());
    // an output directory that cannot be one
    let file = dir.path().join("a_file");
    std::fs::write(&file, b"").unwrap();
    let o = linearize(&file.join("out"), &[]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        has(&e, "a_file: is a file; expected a directory for the output"),
        "{e}"
    );
}

/// docs/linear.md's `--bode torque_z:rate_z@truss_module:120` without the
/// matching `--output`: the error names only the output, not `torque_z`,
/// and lists the outputs; an unknown input is named as an input.
#[test]
fn a_bode_error_names_exactly_the_part_that_does_not_match() {
    let dir = tempfile::tempdir().unwrap();
    let o = linearize(dir.path(), &["--bode", "torque_z:rate_z@truss_module:120"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        has(&e, "`rate_z@truss_module:120` is not an output of this linear model (add it with --output); outputs: attitude_x"),
        "{e}"
    );
    assert!(!has(&e, "`torque_z`"), "{e}");
    let o = linearize(dir.path(), &["--bode", "hinge_torque:nosuch:attitude_z"]);
    let e = stderr(&o);
    assert!(
        has(&e, "`hinge_torque:nosuch` is not an input of this linear model (add it with --input); inputs: torque_x, torque_y, torque_z"),
        "{e}"
    );
    // with the output requested, the same pair works
    let o = linearize(
        dir.path(),
        &[
            "--output",
            "attitude",
            "--output",
            "rate@truss_module:120",
            "--bode",
            "torque_z:rate_z@truss_module:120",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        names_in(dir.path()),
        ["bode.csv", "linear.json", "linear.mat"]
    );
}

/// A scenario that runs for a long time (1e5 s simulated).
fn long_scenario(dir: &Path) -> PathBuf {
    let p = dir.join("long.toml");
    std::fs::write(
        &p,
        "name = \"long\"\nduration = 1.0e5\nlog_interval = 0.05\n[integrator]\nmethod = \"dopri5\"\nrtol = 1e-8\natol = 1e-10\n[initial]\nrate_deg_s = [0.0, 0.0, 0.2]\n",
    )
    .unwrap();
    p
}

/// Wait for `child` at most `secs`; kill it and fail if it is still running.
fn wait_for(mut child: std::process::Child, secs: u64) -> Output {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            panic!("dasfa still running after {secs} s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

/// `-o DIR` with DIR an existing directory: refused at once, not after the
/// whole simulation.
#[test]
fn simulate_into_a_directory_fails_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let scen = long_scenario(dir.path());
    let child = dasfa()
        .arg("simulate")
        .arg(model())
        .arg("--scenario")
        .arg(&scen)
        .args(["--quiet", "-o"])
        .arg(dir.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let o = wait_for(child, 120);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        has(&e, "is a directory; expected the name of the file to write"),
        "{e}"
    );
    assert_eq!(names_in(dir.path()), ["long.toml"]);
}

/// SIGINT / SIGTERM during `simulate`: the log is a complete MCAP file
/// with `/status` "interrupted", no `.tmp` file remains, exit code 130.
#[cfg(unix)]
#[test]
fn an_interrupted_simulation_leaves_a_complete_log_and_no_temporary_file() {
    use dasfa_core::io::mcap_log::{read_log, LogColumn};
    for (sig, name) in [("-INT", "SIGINT"), ("-TERM", "SIGTERM")] {
        let dir = tempfile::tempdir().unwrap();
        let scen = long_scenario(dir.path());
        let out = dir.path().join("out");
        let log = out.join("run.mcap");
        let child = dasfa()
            .arg("simulate")
            .arg(model())
            .arg("--scenario")
            .arg(&scen)
            .args(["--quiet", "-o"])
            .arg(&log)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // the temporary log exists once the run has started
        let t0 = Instant::now();
        while !out.exists() || names_in(&out).is_empty() {
            assert!(t0.elapsed() < Duration::from_secs(120), "no log started");
            std::thread::sleep(Duration::from_millis(50));
        }
        std::thread::sleep(Duration::from_millis(500));
        let k = Command::new("kill")
            .arg(sig)
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(k.success());
        let o = wait_for(child, 120);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(130), "{name}: {e}");
        assert!(has(&e, &format!("interrupted by {name} at t = ")), "{e}");
        assert!(has(&e, "the log up to the interruption is in"), "{e}");
        assert_eq!(
            names_in(&out),
            ["run.mcap"],
            "{name}: temporary files remain"
        );
        let back = read_log(&log).unwrap();
        assert_eq!(
            back.topics["/status"]["level"],
            LogColumn::Text(vec!["interrupted".into()])
        );
        assert_eq!(back.meta("result", "status"), Some("interrupted"));
        assert!(back.topics["/attitude"]["t"].rows() >= 1);
        assert!(back
            .meta("result", "message")
            .unwrap()
            .starts_with(&format!("interrupted by {name}")));
    }
}

/// Every output gets the mode the user's umask gives a new file (seen: the
/// MCAP log was 0600, the temporary file's mode).
#[cfg(unix)]
#[test]
fn outputs_get_the_mode_of_the_users_umask() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let scen = dir.path().join("short.toml");
    std::fs::write(
        &scen,
        "name = \"short\"\nduration = 0.2\nlog_interval = 0.1\n[integrator]\nmethod = \"dopri5\"\n",
    )
    .unwrap();
    let bin = env!("CARGO_BIN_EXE_dasfa");
    let script = format!(
        "umask 027 && '{bin}' simulate '{m}' --scenario '{s}' -q -o '{d}/run.mcap' && '{bin}' build '{m}' -q -o '{d}/b' && '{bin}' linearize '{m}' -q -o '{d}/l'",
        m = model().display(),
        s = scen.display(),
        d = dir.path().display()
    );
    let o = Command::new("sh").args(["-c", &script]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["run.mcap", "b/model.json", "l/linear.json", "l/linear.mat"] {
        let mode = std::fs::metadata(dir.path().join(f))
            .unwrap()
            .permissions()
            .mode()
            & 0o777;
        assert_eq!(mode, 0o640, "{f}: {mode:o}");
    }
}

/// An OS error is printed once, with the user's path and not the internal
/// temporary one (`/proc/self` refuses new files, also to root).
#[cfg(target_os = "linux")]
#[test]
fn an_os_error_is_printed_once_with_the_users_path() {
    let o = dasfa()
        .arg("build")
        .arg(model())
        .args(["-q", "-o", "/proc/self"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(has(&e, "/proc/self/model.json: "), "{e}");
    assert_eq!(
        e.matches("oserror").count() + e.matches("os error").count(),
        1,
        "{e}"
    );
    assert!(!has(&e, ".tmp") && !has(&e, "dasfa-tmp"), "{e}");
}

/// `dasfa reduce -o DIR` writes the reduced model as linear.json and
/// linear.mat (the format of `dasfa linearize`), equal to the library's.
#[test]
fn reduce_writes_the_reduced_model() {
    use dasfa_core::io::linear_json::read_linear_json;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("red");
    let o = dasfa()
        .arg("reduce")
        .arg(model())
        .args(["--order", "20", "--method", "balanced", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("wrote "));
    assert_eq!(names_in(&out), ["linear.json", "linear.mat"]);
    let lf = read_linear_json(&out.join("linear.json")).unwrap();
    let ss = &lf.state_space;
    assert_eq!(ss.n_states(), 20);
    assert_eq!(ss.input_names, ["torque_x", "torque_y", "torque_z"]);
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("linear.json")).unwrap()).unwrap();
    assert_eq!(j["schema"], "dasfa-linear");
    assert_eq!(j["reduction"]["method"], "balanced");
    assert_eq!(j["reduction"]["order"], 20);
    assert_eq!(
        lf.frequencies_hz.len(),
        j["frequencies_hz"].as_array().unwrap().len()
    );
    let mat = std::fs::read(out.join("linear.mat")).unwrap();
    assert!(mat.starts_with(b"MATLAB 5.0 MAT-file"));
    // the same reduction from the library
    use dasfa_core::reduction::{modal_system, parse_options, reduce, Cut, Method, ReductionSpec};
    let doc = dasfa_core::model::load_model(&model()).unwrap();
    let sc = &doc.spacecraft;
    let m = dasfa_core::assembly::Assembler::new(sc)
        .unwrap()
        .assemble()
        .unwrap();
    let opts = parse_options(doc.reduction.as_ref(), doc.linear.as_ref(), &doc.origin).unwrap();
    let som = dasfa_core::linear::SecondOrderModel::from_system(sc, &m, &opts).unwrap();
    let sys = modal_system(&som).unwrap();
    let spec = ReductionSpec {
        method: Method::Balanced,
        cut: Cut::Order(20),
        cluster_tolerance: None,
        residualize: false,
    };
    let r = reduce(&sys, &spec).unwrap();
    assert_eq!(ss.A, r.model.A);
    assert_eq!(ss.B, r.model.B);
    assert_eq!(ss.C, r.model.C);
    assert_eq!(ss.output_names, r.model.output_names);
    // -o with several methods: refused before the work
    let o = dasfa()
        .arg("reduce")
        .arg(model())
        .args(["--order", "20", "-o"])
        .arg(dir.path().join("two"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        has(&e, "-o writes one reduced model: give one --method"),
        "{e}"
    );
    assert!(!dir.path().join("two").exists());
}
