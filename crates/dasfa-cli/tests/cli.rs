//! The `dasfa` command line, run as a user would.

#[path = "cli/docs.rs"]
mod docs;
mod golden;
mod outputs;
mod report;

use std::path::Path;
use std::process::Command;

use dasfa_tests::python::python;

fn dasfa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dasfa"))
}

/// `dasfa build MODEL -o OUT`.
fn build(
    model: impl AsRef<std::ffi::OsStr>,
    out: impl AsRef<std::ffi::OsStr>,
) -> std::process::Output {
    dasfa()
        .arg("build")
        .arg(model)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

fn examples() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

#[test]
fn build_writes_model_json_and_prints_a_summary() {
    let out = tempfile::tempdir().unwrap();
    let o = dasfa()
        .args(["build"])
        .arg(examples().join("dasfa2/model.toml"))
        .arg("-o")
        .arg(out.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("completeness"), "{stdout}");
    assert!(stdout.contains("system modes"), "{stdout}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("model.json")).unwrap())
            .unwrap();
    assert_eq!(j["schema"], "dasfa-model");
    let n = j["dof_names"].as_array().unwrap().len();
    assert_eq!(j["mass_matrix"].as_array().unwrap().len(), n);
    assert_eq!(j["system_modes"]["n_rigid"], 6);
    // the paper's named coefficients are the blocks of M: check F_sai by DOF names
    let names: Vec<&str> = j["dof_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let app = &j["appendages"][0];
    let name = app["name"].as_str().unwrap();
    let cols: Vec<usize> = names
        .iter()
        .enumerate()
        .filter(|(_, s)| s.starts_with(&format!("eta_{name}_")))
        .map(|(i, _)| i)
        .collect();
    let f_sai = app["coefficients"]["F_sai"].as_array().unwrap();
    for r in 0..3 {
        for (c, &col) in cols.iter().enumerate() {
            let m = j["mass_matrix"][3 + r][col].as_f64().unwrap();
            assert_eq!(f_sai[r][c].as_f64().unwrap(), m);
        }
    }
}

#[test]
fn angle_override_changes_the_model() {
    let out = tempfile::tempdir().unwrap();
    let o = dasfa()
        .arg("build")
        .arg(examples().join("dasfa2/model.toml"))
        .args(["--angle", "array_py=75", "-q", "-o"])
        .arg(out.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stdout.is_empty(), "--quiet prints nothing");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("model.json")).unwrap())
            .unwrap();
    assert!((j["hinge_angles_deg"]["array_py"].as_f64().unwrap() - 75.0).abs() < 1e-12);
}

#[test]
fn failed_run_writes_nothing_and_names_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let bad = std::fs::read_to_string(examples().join("dasfa2/model.toml"))
        .unwrap()
        .replace("body_grid = 120", "body_grid = 999");
    std::fs::write(dir.path().join("model.toml"), bad).unwrap();
    for f in ["truss_module.json", "solar_array.json", "antenna.json"] {
        std::fs::copy(examples().join("dasfa2").join(f), dir.path().join(f)).unwrap();
    }
    let out = dir.path().join("out");
    let o = build(dir.path().join("model.toml"), &out);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("appendage[0].attach.body_grid") && err.contains("999"),
        "{err}"
    );
    assert!(!out.join("model.json").exists());
    let o = dasfa()
        .args(["build", "--angle", "nosuch=3"])
        .arg(examples().join("dasfa1/model.toml"))
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no appendage named `nosuch`"));
}

#[test]
fn help_shows_an_example() {
    let o = dasfa().arg("--help").output().unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("dasfa build examples/"));
    let o = dasfa().args(["build", "--help"]).output().unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("Example:"));
    let o = dasfa().arg("frobnicate").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

fn copy_dir(src: &Path, dst: &Path) {
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn build_applies_reduction_and_reduce_compares_methods() {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&examples().join("dasfa2"), dir.path());
    let model = dir.path().join("model.toml");
    let mut text = std::fs::read_to_string(&model).unwrap();
    text.push_str("\n[reduction]\nmethod = \"balanced\"\norder = 26\nresidualize = true\n");
    std::fs::write(&model, &text).unwrap();
    let out = dir.path().join("out");
    let o = build(&model, &out);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("reduction `balanced`") && stdout.contains("cut:"),
        "{stdout}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("model.json")).unwrap()).unwrap();
    let r = &j["reduction"];
    assert_eq!(r["order"], 26);
    assert!(r["error_bound"].as_f64().unwrap() >= r["measured"]["hinf_error"].as_f64().unwrap());
    assert_eq!(r["reduced_model"]["A"].as_array().unwrap().len(), 26);
    let o = dasfa()
        .arg("reduce")
        .arg(&model)
        .args(["--order", "20"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for m in [
        "modal_cost",
        "balanced",
        "modal_balanced",
        "subsystem_balanced",
        "measured H-inf error",
    ] {
        assert!(stdout.contains(m), "{m} missing in\n{stdout}");
    }
    // named channels on the command line, as for `dasfa linearize`
    let o = dasfa()
        .arg("reduce")
        .arg(&model)
        .args(["--order", "20", "--method", "balanced"])
        .args(["--input", "force_z@array_my:106", "--input", "torque_z"])
        .args(["--output", "disp_z@array_my:106", "--output", "rate_z"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("inputs: force_z@array_my:106, torque_z")
            && stdout.contains("outputs: disp_z@array_my:106, rate_z"),
        "{stdout}"
    );
    // channels in [reduction] (outputs) and [linear] (inputs) reach model.json
    let chan = text.replace(
        "residualize = true\n",
        "residualize = true\noutputs = [\"rate@array_my:106\"]\n\n[linear]\ninputs = [\"torque_x\"]\noutputs = [\"attitude\"]\n",
    );
    std::fs::write(&model, &chan).unwrap();
    let o = dasfa()
        .arg("build")
        .arg(&model)
        .arg("-o")
        .arg(&out)
        .arg("-q")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("model.json")).unwrap()).unwrap();
    let rm = &j["reduction"]["reduced_model"];
    assert_eq!(rm["input_names"], serde_json::json!(["torque_x"]));
    assert_eq!(
        rm["output_names"],
        serde_json::json!([
            "rate_x@array_my:106",
            "rate_y@array_my:106",
            "rate_z@array_my:106"
        ])
    );
    // an unknown channel in [reduction] names the key and its line
    std::fs::write(
        &model,
        chan.replace("rate@array_my:106", "rate@array_my:9999"),
    )
    .unwrap();
    let o = build(&model, &out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr.contains("9999"), "{stderr}");
    // a bad key is an error naming it
    std::fs::write(&model, text.replace("order = 26", "ordr = 26")).unwrap();
    let o = build(&model, &out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr.contains("reduction.ordr"), "{stderr}");
}

fn json_file(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

/// `dasfa linearize` writes linear.json and linear.mat with the requested
/// named channels, and the same matrices as a direct library call.
#[test]
fn linearize_writes_named_channels_equal_to_the_library() {
    use dasfa_core::assembly::Assembler;
    use dasfa_core::linear::{InputSpec, LinearOptions, OutputSpec, SecondOrderModel, Translation};
    let out = tempfile::tempdir().unwrap();
    let model = examples().join("dasfa2/model.toml");
    let o = dasfa()
        .arg("linearize")
        .arg(&model)
        .args([
            "--angle",
            "array_py=40",
            "--input",
            "torque_z",
            "--input",
            "force_z@array_py:106",
            "--output",
            "attitude",
            "--output",
            "rate@truss_module:120",
            "--bode",
            "torque_z:attitude_z",
            "--bode-range",
            "0.01,10,20",
            "--quiet",
            "-o",
        ])
        .arg(out.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = json_file(&out.path().join("linear.json"));
    assert_eq!(j["schema"], "dasfa-linear");
    let names = |k: &str| -> Vec<String> {
        j[k].as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(names("input_names"), ["torque_z", "force_z@array_py:106"]);
    let outputs = names("output_names");
    for n in ["attitude_x", "attitude_z", "rate_y@truss_module:120"] {
        assert!(outputs.iter().any(|o| o == n), "{n} not in {outputs:?}");
    }
    // the same model from the library
    let doc = dasfa_core::model::load_model(&model).unwrap();
    let sc = &doc.spacecraft;
    let mut angles = sc.default_angles();
    angles[sc.appendage_index("array_py").unwrap()] = 40f64.to_radians();
    let asm = Assembler::new(sc).unwrap();
    let m = asm.assemble_at(&angles).unwrap();
    let opts = LinearOptions {
        inputs: ["torque_z", "force_z@array_py:106"]
            .iter()
            .map(|s| InputSpec::parse(s).unwrap())
            .collect(),
        outputs: ["attitude", "rate@truss_module:120"]
            .iter()
            .map(|s| OutputSpec::parse(s).unwrap())
            .collect(),
        translation: Translation::Eliminate,
    };
    let ss = SecondOrderModel::from_system(sc, &m, &opts)
        .unwrap()
        .to_state_space()
        .unwrap();
    assert_eq!(outputs, ss.output_names);
    for (k, lib) in [("A", &ss.A), ("B", &ss.B), ("C", &ss.C), ("D", &ss.D)] {
        let cli = matrix(&j[k]);
        assert_eq!(cli.len(), lib.nrows(), "{k} rows");
        for (r, row) in cli.iter().enumerate() {
            assert_eq!(row.len(), lib.ncols(), "{k} columns");
            for (c, x) in row.iter().enumerate() {
                assert_eq!(*x, lib[(r, c)], "{k}[{r}][{c}]");
            }
        }
    }
    let bode = std::fs::read_to_string(out.path().join("bode.csv")).unwrap();
    assert!(bode.starts_with("frequency_hz,torque_z->attitude_z magnitude_db"));
    assert_eq!(bode.lines().count(), 21);
    let mat = out.path().join("linear.mat");
    let head = std::fs::read(&mat).unwrap();
    assert!(head.starts_with(b"MATLAB 5.0 MAT-file"));
    if let Some(py) = python("linearize: linear.mat in scipy", "scipy.io, numpy") {
        let script = r#"
import json, sys
import numpy as np, scipy.io
m = scipy.io.loadmat(sys.argv[1])
j = json.load(open(sys.argv[2]))
for k in "ABCD":
    assert np.array_equal(m[k], np.array(j[k], dtype=float).reshape(m[k].shape)), k
assert [str(x[0]) for x in m["input_names"].ravel()] == j["input_names"]
assert [str(x[0]) for x in m["output_names"].ravel()] == j["output_names"]
print("ok")
"#;
        py.run(script, [&mat, &out.path().join("linear.json")]);
    }
}

/// `dasfa build` embeds the linear model when model.toml has a `[linear]`
/// table: the same document `dasfa linearize` writes.
#[test]
fn build_embeds_the_linear_model() {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&examples().join("dasfa2"), dir.path());
    let model = dir.path().join("model.toml");
    let mut text = std::fs::read_to_string(&model).unwrap();
    text.push_str(
        "\n[linear]\nangles = { array_py = 45.0 }\ninputs = [\"torque\", \"force_x@array_my:106\"]\noutputs = [\"attitude\", \"rate\", \"modes:antenna\"]\n",
    );
    std::fs::write(&model, &text).unwrap();
    let out = dir.path().join("out");
    let o = dasfa()
        .arg("build")
        .arg(&model)
        .args(["--quiet", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = json_file(&out.join("model.json"));
    let lin = &j["linear"];
    assert_eq!(lin["schema"], "dasfa-linear");
    assert_eq!(lin["input_names"][3], "force_x@array_my:106");
    let o = dasfa()
        .arg("linearize")
        .arg(&model)
        .args(["--quiet", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let l = json_file(&out.join("linear.json"));
    for k in [
        "A",
        "B",
        "C",
        "D",
        "input_names",
        "output_names",
        "frequencies_hz",
    ] {
        assert_eq!(lin[k], l[k], "{k}");
    }
    assert!((lin["hinge_angles_deg"]["array_py"].as_f64().unwrap() - 45.0).abs() < 1e-12);
    // no [linear] table: no key
    let o = dasfa()
        .arg("build")
        .arg(examples().join("dasfa2/model.toml"))
        .args(["--quiet", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(json_file(&out.join("model.json")).get("linear").is_none());
}

const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// Check a log with the `mcap` Python package (when importable): the
/// channels (the JSON topics, `/target` with a PD controller, the Foxglove
/// `/tf` and `/scene` with their schemas and one message per sample), `n`
/// attitude samples, monotone time, and the final status.
fn check_mcap(path: &Path, n: usize, status: &str, message: &str) {
    let bytes = std::fs::read(path).unwrap();
    assert!(
        bytes.starts_with(MCAP_MAGIC) && bytes.ends_with(MCAP_MAGIC),
        "not a complete MCAP file"
    );
    let Some(py) = python("check_mcap", "mcap.reader") else {
        return;
    };
    let script = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    summary = r.get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    att, status, last, counts = 0, [], -1, {}
    for schema, channel, message in r.iter_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic == "/attitude":
            att += 1
            assert message.log_time >= last
            last = message.log_time
        if channel.topic == "/status":
            status.append(json.loads(message.data))
    md = {m.name: m.metadata for m in r.iter_metadata()}
# the JSON topics, and the PD target and the Foxglove scene when written
json_topics = {"/attitude", "/rates", "/hinges", "/modes", "/inputs", "/nodes", "/energy", "/status"}
foxglove = {"/tf": "foxglove.FrameTransforms", "/scene": "foxglove.SceneUpdate"}
assert json_topics <= set(channels) <= json_topics | {"/target"} | set(foxglove), sorted(channels)
for t in json_topics | {"/target"}:
    if t in channels:
        assert channels[t].message_encoding == "json", t
assert att == int(sys.argv[2]), att
for t, name in foxglove.items():
    c = channels[t]  # at every log sample by default (scene_interval)
    assert c.message_encoding == "protobuf" and summary.schemas[c.schema_id].name == name, t
    assert counts.get(t, 0) == att, (t, counts)
assert len(status) == 1 and status[0]["level"] == sys.argv[3], status
assert sys.argv[4] in status[0]["message"], status
assert md["dasfa"]["model"] == "dasfa2_example", md
assert md["result"]["status"] == sys.argv[3], md
print("ok")
"#;
    let n = n.to_string();
    let args = [n.as_str(), status, message].map(std::ffi::OsStr::new);
    py.run(script, std::iter::once(path.as_os_str()).chain(args));
}

/// `dasfa simulate`: a short run writes a complete, readable log; a run that
/// stops on an error exits 1, names the error and still leaves a complete
/// log with the error as its last status.
#[test]
fn simulate_writes_a_complete_log_also_on_error() {
    let dir = tempfile::tempdir().unwrap();
    let scen = dir.path().join("short.toml");
    std::fs::write(
        &scen,
        r#"name = "short"
duration = 0.5
log_interval = 0.05
outputs = ["rate@truss_module:120"]
[integrator]
method = "dopri5"
rtol = 1e-6
atol = 1e-8
[initial]
rate_deg_s = [0.0, 0.0, 0.2]
[[input]]
channel = "torque_z"
profile = "pulse"
value = 5.0
start = 0.1
duration = 0.2
"#,
    )
    .unwrap();
    let log = dir.path().join("run.mcap");
    let o = dasfa()
        .arg("simulate")
        .arg(examples().join("dasfa2/model.toml"))
        .arg("--scenario")
        .arg(&scen)
        .arg("-o")
        .arg(&log)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("0.5 s simulated"), "{stdout}");
    check_mcap(&log, 11, "ok", "completed");
    // tolerances that cannot be met: the integrator gives up after the first sample
    let bad = dir.path().join("bad.toml");
    let text = std::fs::read_to_string(&scen)
        .unwrap()
        .replace("rtol = 1e-6", "rtol = 1e-300")
        .replace("atol = 1e-8", "atol = 1e-300");
    std::fs::write(&bad, text).unwrap();
    let log = dir.path().join("bad.mcap");
    let o = dasfa()
        .arg("simulate")
        .arg(examples().join("dasfa2/model.toml"))
        .arg("--scenario")
        .arg(&bad)
        .args(["--quiet", "-o"])
        .arg(&log)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("step size fell") && stderr.contains("the log up to the error is in"),
        "{stderr}"
    );
    check_mcap(&log, 1, "error", "step size fell");
    // regression (issue 10): a 1e300 N m pulse used to shrink dopri5's step
    // without end; it stops at the pulse with the time, the step and the
    // likely cause, and the log is closed with that status
    let huge = dir.path().join("huge.toml");
    let text = std::fs::read_to_string(&scen)
        .unwrap()
        .replace("value = 5.0", "value = 1e300");
    std::fs::write(&huge, text).unwrap();
    let log = dir.path().join("huge.mcap");
    let o = dasfa()
        .arg("simulate")
        .arg(examples().join("dasfa2/model.toml"))
        .arg("--scenario")
        .arg(&huge)
        .args(["--quiet", "-o"])
        .arg(&log)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("step size fell")
            && (stderr.contains("at t = 0.1") || stderr.contains("at t = 0.0999"))
            && stderr.contains("likely"),
        "{stderr}"
    );
    // samples at 0 and 0.05 s, and at 0.1 s: the pulse's start is a
    // breakpoint, so the integration ends a step exactly there (the state
    // reached from the left) and fails on the first step into the pulse
    check_mcap(&log, 3, "error", "step size fell");
}

#[test]
fn model_errors_show_the_offending_line_of_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad = std::fs::read_to_string(examples().join("dasfa2/model.toml"))
        .unwrap()
        .replace("body_grid = 120", "body_grid = 999");
    std::fs::write(dir.path().join("model.toml"), bad).unwrap();
    for f in ["truss_module.json", "solar_array.json", "antenna.json"] {
        std::fs::copy(examples().join("dasfa2").join(f), dir.path().join(f)).unwrap();
    }
    let o = build(dir.path().join("model.toml"), dir.path().join("out"));
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    // the message names file, line and key; the snippet shows that line, the key marked
    assert!(err.contains("line 28"), "{err}");
    assert!(err.contains("attach = { body_grid = 999 }"), "{err}");
    assert!(err.contains("`appendage[0].attach.body_grid`"), "{err}");
}

#[test]
fn malformed_arguments_are_usage_errors() {
    let model = examples().join("dasfa2/model.toml");
    let out = tempfile::tempdir().unwrap();
    let o_dir = out.path().to_str().unwrap();
    for args in [
        vec!["build", "--angle", "array_py", "-o", o_dir],
        vec!["build", "--angle", "array_py=thirty", "-o", o_dir],
        vec!["build", "--format", "yaml", "-o", o_dir],
        vec!["linearize", "--bode-range", "10,1,5", "-o", o_dir],
        vec!["linearize", "--input", "torqu", "-o", o_dir],
        vec!["reduce", "--tolerance", "2"],
        vec!["reduce", "--method", "balance"],
    ] {
        let o = dasfa()
            .args(&args[..1])
            .arg(&model)
            .args(&args[1..])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains("invalid value"), "{args:?}: {stderr}");
    }
    let o = dasfa()
        .arg("simulate")
        .arg(&model)
        .args(["--scenario", "x.toml", "--equations", "exact"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("`exact`: expected \"full\" or \"paper\""),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn boom_fixture(f: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/nastran/mystran_antenna_boom_mm_t")
        .join(f)
}

#[test]
fn inspect_warns_of_a_truncated_f06_and_build_of_assumed_units() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::copy(boom_fixture("antenna_boom.bdf"), d.join("boom.bdf")).unwrap();
    // the f06 cut where the block of mode 23 begins
    let text = std::fs::read(boom_fixture("antenna_boom.F06")).unwrap();
    let s: String = text.iter().map(|&c| c as char).collect();
    let i = s.find("OUTPUT FOR EIGENVECTOR       23").unwrap();
    let i = s[..i].rfind('\n').unwrap() + 1;
    std::fs::write(d.join("boom.F06"), &text[..i]).unwrap();
    let o = dasfa()
        .arg("inspect")
        .arg(d.join("boom.F06"))
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("48 eigenvalue rows, 22 eigenvectors"), "{out}");
    assert!(
        out.contains("WARNING: no model can be built from this file: ")
            && out.contains("eigenvector of mode 23"),
        "{out}"
    );
    // the whole file under [model].units = m / kg: build prints the units WARNING
    std::fs::copy(boom_fixture("antenna_boom.F06"), d.join("boom.F06")).unwrap();
    std::fs::write(
        d.join("model.toml"),
        "[model]\nname = \"boom\"\nunits = { length = \"m\", mass = \"kg\" }\n\n[core]\nmass = 20.0\n\
         inertia = [[2.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 4.0]]\n\n[[appendage]]\nname = \"boom\"\n\
         modal = \"boom.F06\"\nclamp_grid = 301\nattach = { core = [0.5, 0.0, 0.0] }\n",
    )
    .unwrap();
    let o = build(d.join("model.toml"), d.join("out"));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out.contains("WARNING: ")
            && out.contains("m/kg assumed from model.toml `[model].units`")
            && out.contains("total mass 7.0000e-3 kg and its size 2.0000e3 m"),
        "{out}"
    );
}

#[test]
fn inspect_reads_the_open_format() {
    let f = examples().join("dasfa1/solar_array.json");
    let o = dasfa().arg("inspect").arg(&f).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("(open modal format)"), "{out}");
    assert!(
        out.contains("invariants from: nodal masses + mode shapes"),
        "{out}"
    );
    let o = dasfa()
        .arg("inspect")
        .arg(&f)
        .arg("--json")
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "open");
    let n = v["modes"].as_u64().unwrap() as usize;
    assert!(n > 0);
    assert_eq!(v["frequencies_hz"].as_array().unwrap().len(), n);
    let c = v["completeness"]["translation"].as_array().unwrap();
    assert!(c
        .iter()
        .all(|x| x.as_f64().unwrap() > 0.0 && x.as_f64().unwrap() <= 1.0 + 1e-9));
}

/// Issue 10: the build summary flags completeness below 0.90 per axis with
/// what would raise it, and prints the core-fixed effective-mass table.
#[test]
fn build_summary_flags_low_completeness_and_prints_core_fixed_masses() {
    let out = tempfile::tempdir().unwrap();
    let o = build(examples().join("dasfa2/model.toml"), out.path());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = json_file(&out.path().join("model.json"));
    // every flagged axis is below 0.90 in model.json's completeness, and the
    // modes it proposes reach 0.90 by the selection report's own fractions
    let below = j["completeness_check"]["below_target"].as_array().unwrap();
    assert!(!below.is_empty());
    for b in below {
        let name = b["component"].as_str().unwrap();
        let a = b["axis"].as_u64().unwrap() as usize;
        let comp = j["components"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == name)
            .unwrap();
        let c = &comp["completeness"];
        let reached = if a < 3 {
            c["translation"][a].as_f64().unwrap()
        } else {
            c["rotation"][a - 3].as_f64().unwrap()
        };
        assert!(reached < 0.90, "{name} axis {a}: {reached}");
        assert!((reached - b["reached"].as_f64().unwrap()).abs() < 1e-12);
        let sel = &comp["selection"];
        let add: Vec<u64> = b["add_modes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        if add.is_empty() {
            let all = sel["completeness_all_modes"][a].as_f64().unwrap();
            assert!(all < 0.90, "{name} axis {a}: all modes give {all}");
        } else {
            let dropped = sel["dropped"].as_array().unwrap();
            let extra: f64 = add
                .iter()
                .map(|id| {
                    let k = dropped
                        .iter()
                        .position(|d| d.as_u64() == Some(*id))
                        .unwrap();
                    sel["dropped_effective_mass_fraction"][k][a]
                        .as_f64()
                        .unwrap()
                })
                .sum();
            assert!(
                reached + extra >= 0.90,
                "{name} axis {a}: {reached} + {extra}"
            );
        }
    }
    for line in EXPECTED_FLAGS {
        assert!(stdout.contains(line), "missing `{line}` in\n{stdout}");
    }
    // the core-fixed table: header, and the all-modes row equals the column
    // sums of model.json's effective-mass fractions
    assert!(
        stdout.contains("core-fixed modes (core held, v = omega = 0):"),
        "{stdout}"
    );
    let fr = matrix(&j["system_modes"]["core_fixed"]["effective_mass_fraction"]);
    let n = fr.len();
    let sums: Vec<String> = (0..6)
        .map(|a| format!("{:.3}", fr.iter().map(|r| r[a]).sum::<f64>()))
        .collect();
    let row = format!("   all {n} modes: {}", sums.join("  "));
    assert!(stdout.contains(&row), "missing `{row}` in\n{stdout}");
}

/// Flags `dasfa build examples/dasfa2/model.toml` prints (issue 10: the
/// truss module's Tz 0.34, array_py's Tx that only a longer FE run raises,
/// the antenna's Tx 0.00).
const EXPECTED_FLAGS: [&str; 3] = [
    "   completeness: translation 0.9277 0.9361 0.3427   rotation 0.9989 0.9982 0.9994\n   below 0.90 on Tz: 0.3427; keeping modes 28, 24, 18, 33 too gives 0.92 (add them to `modes`, or use modes = { completeness = 0.9 })\n",
    "   below 0.90 on Tx: 0.8665; all the modes of the modal file give 0.87: extract more modes in the FE run (a higher upper frequency or more roots on EIGRL) until this axis reaches 0.90\n",
    "   below 0.90 on Tx: 0.0000; keeping mode 10 too gives 0.90 (add it to `modes`, or use modes = { completeness = 0.9 })\n",
];

/// Issue 10: `dasfa reduce --method modal_cost` reports mode costs ranked as
/// the cut ranks them, its "largest dropped value" is the first dropped
/// mode's cost, and the pointwise relative error is explained, not the headline.
#[test]
fn reduce_reports_mode_costs_and_explains_the_pointwise_error() {
    let o = dasfa()
        .arg("reduce")
        .arg(examples().join("dasfa2/model.toml"))
        .args(["--order", "20", "--method", "modal_cost", "--verbose"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cell = |label: &str| -> String {
        stdout
            .lines()
            .find(|l| l.starts_with(label))
            .unwrap_or_else(|| panic!("no `{label}` row in\n{stdout}"))
            .split_whitespace()
            .last()
            .unwrap()
            .to_string()
    };
    // the verbose ranking: rows `rank cost share mode freq`, decreasing cost
    let rows: Vec<Vec<String>> = stdout
        .lines()
        .map(|l| l.split_whitespace().map(String::from).collect::<Vec<_>>())
        .filter(|w| w.len() == 5 && w[0].parse::<usize>().is_ok() && w[1].contains('e'))
        .collect();
    let costs: Vec<f64> = rows.iter().map(|w| w[1].parse().unwrap()).collect();
    assert!(costs.len() > 7, "{stdout}");
    assert!(costs.windows(2).all(|w| w[0] >= w[1]), "{stdout}");
    // the rigid part has 6 states: order 20 keeps 7 modes; the 8th is the largest dropped
    assert!(
        stdout.contains("----- cut: 7 modes (14 elastic states) kept,"),
        "{stdout}"
    );
    let dropped: f64 = cell("largest dropped value").parse().unwrap();
    assert!(
        (dropped - costs[7]).abs() <= 1e-3 * costs[7],
        "{dropped} vs {}",
        costs[7]
    );
    assert!(dropped > 0.0);
    // the headline is the peak-relative error; the pointwise one is explained
    let peak: f64 = cell("peak rel. error (pairs)").parse().unwrap();
    let pointwise: f64 = cell("pointwise rel. error (*)").parse().unwrap();
    assert!(peak <= pointwise, "{peak} > {pointwise}");
    assert!(stdout.contains("(*) largest pointwise |dG_ij| / |G_ij| over the pairs and the grid: it peaks near a channel's anti-resonances, where |G_ij| is small; the peak-relative error max |dG_ij| / max |G_ij| is the figure to read"), "{stdout}");
    assert!(!stdout.contains("max rel. error (pairs)"), "{stdout}");
}

/// Issue 10: a rigid-core-only model has no elastic modes to report, a zero
/// (not -0) bound, and an order above its states is said, not cut silently.
#[test]
fn reduce_rigid_core_only_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.toml");
    std::fs::write(
        &model,
        "[model]\nname = \"rigid\"\n\n[core]\nmass = 100.0\ncenter_of_mass = [0.0, 0.0, 0.0]\ninertia = [[10.0, 0.0, 0.0], [0.0, 12.0, 0.0], [0.0, 0.0, 8.0]]\n",
    )
    .unwrap();
    let o = dasfa()
        .arg("reduce")
        .arg(&model)
        .args(["--order", "10", "--verbose"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains(
            "model `rigid`: 6 states (6 rigid-body), no elastic modes (nothing to reduce)"
        ),
        "{stdout}"
    );
    assert!(
        stdout.contains("note: order 10 exceeds the 6 states of the model; all kept"),
        "{stdout}"
    );
    assert!(!stdout.contains("-0.0"), "{stdout}");
    assert!(!stdout.contains("0 elastic modes"), "{stdout}");
    assert!(!stdout.contains("failed"), "{stdout}");
    let o = build(&model, dir.path().join("out"));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("system modes (free-free): 6 rigid-body, no elastic modes\n")
            && stdout.contains("core-fixed modes: none (the model has no flexible coordinates)\n"),
        "{stdout}"
    );
}

/// `dasfa linearize --angle array_py=0:60:30`: point k of lpv.json is the
/// linear.json of `--angle array_py=angle_k` (the other hinges from
/// `[linear].angles` in both), in the same state basis; `--campbell` writes
/// one row per angle and branch. Misused options are refused before any work.
#[test]
fn linearize_over_a_grid_writes_the_single_models_in_one_basis() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for f in ["antenna.json", "solar_array.json"] {
        std::fs::copy(examples().join("dasfa1").join(f), d.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(examples().join("dasfa1/model.toml")).unwrap()
        + "\n[linear]\nangles = { array_my = 10.0 }\n";
    let model = d.join("model.toml");
    std::fs::write(&model, text).unwrap();
    let run = |args: &[&str], out: &Path| {
        let o = dasfa()
            .arg("linearize")
            .arg(&model)
            .args(args)
            .args(["--quiet", "-o"])
            .arg(out)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let set_dir = d.join("set");
    run(
        &[
            "--angle",
            "array_py=0:60:30",
            "--campbell",
            "--bode-range",
            "0.01,100,40",
        ],
        &set_dir,
    );
    let set = json_file(&set_dir.join("lpv.json"));
    assert_eq!(set["schema"], "dasfa-lpv");
    assert!(!set_dir.join("linear.json").exists());
    let hinges: Vec<&str> = set["hinge_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let (ip, im) = (
        hinges.iter().position(|h| *h == "array_py").unwrap(),
        hinges.iter().position(|h| *h == "array_my").unwrap(),
    );
    for (k, deg) in [0.0, 30.0, 60.0].iter().enumerate() {
        let a = &set["angles_deg"][k];
        assert!((a[ip].as_f64().unwrap() - deg).abs() < 1e-12);
        assert!(
            (a[im].as_f64().unwrap() - 10.0).abs() < 1e-12,
            "[linear].angles"
        );
        let one = d.join(format!("single{k}"));
        run(&["--angle", &format!("array_py={deg}")], &one);
        let s = json_file(&one.join("linear.json"));
        assert_eq!(s["state_names"], set["state_names"], "one basis");
        assert_eq!(s["output_names"], set["output_names"]);
        for x in ["A", "B", "C", "D"] {
            let (p, q) = (matrix(&set[x][k]), matrix(&s[x]));
            assert_eq!(p.len(), q.len(), "{x}");
            let scale = q.iter().flatten().fold(1.0f64, |m, v| m.max(v.abs()));
            for (rp, rq) in p.iter().zip(&q) {
                for (u, v) in rp.iter().zip(rq) {
                    assert!((u - v).abs() <= 1e-12 * scale, "point {k} {x}: {u} vs {v}");
                }
            }
        }
    }
    let csv = std::fs::read_to_string(set_dir.join("campbell.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("angle_deg,branch,frequency_hz,mac_to_previous,mode")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let branches = rows.iter().filter(|r| r[0] == 0.0).count();
    assert!(branches > 3);
    assert_eq!(rows.len(), 3 * branches);
    for (args, msg) in [
        (
            vec!["--campbell"],
            "--campbell needs an --angle with several values",
        ),
        (
            vec!["--reduce-order", "10"],
            "--reduce-order is for a model set",
        ),
        (
            vec![
                "--angle",
                "array_py=0:60:30",
                "--bode",
                "torque_z:attitude_z",
            ],
            "--bode needs one value per --angle",
        ),
        (
            vec![
                "--angle",
                "array_py=0:60:30",
                "--angle",
                "antenna=0,10",
                "--campbell",
            ],
            "--campbell is along one appendage's angles",
        ),
    ] {
        let o = dasfa()
            .arg("linearize")
            .arg(&model)
            .args(&args)
            .arg("-o")
            .arg(d.join("bad"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr.contains(msg), "{args:?}: {stderr}");
    }
}
