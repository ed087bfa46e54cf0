//! Golden files: today's outputs of the examples (tests/data/golden/, its
//! README says how they were made), compared with what the binary writes now.
//!
//! Every golden key must exist with the same structure (added keys are
//! allowed); strings, booleans and nulls are equal; numbers agree to a
//! relative tolerance of 1e-9, relative to the larger of the two values or,
//! for round-off-sized entries of a matrix or vector, to the largest
//! magnitude of the array that holds them (a 1e-17 next to entries of 1e3
//! is zero to the same tolerance).
//!
//! `DASFA_UPDATE_GOLDEN=1 cargo test -p dasfa-cli --test cli golden` rewrites
//! the golden files from the current binary (review the diff before
//! committing it).

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{json, Map, Value};

/// Relative tolerance of numbers.
const RTOL: f64 = 1e-9;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn golden_dir() -> PathBuf {
    repo().join("tests/data/golden")
}

/// `dasfa ARGS` run in the repository root (so the paths the outputs record
/// are the relative `examples/...` ones); panics with stderr on failure.
fn run(args: &[&str], out: &Path) {
    let o = Command::new(env!("CARGO_BIN_EXE_dasfa"))
        .current_dir(repo())
        .args(args)
        .arg("-o")
        .arg(out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "dasfa {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Compare `now` with `golden` at `at` (a JSON path for messages); `scale`
/// is the largest magnitude of the innermost numeric array holding them.
fn compare(golden: &Value, now: &Value, at: &str, scale: f64, errs: &mut Vec<String>) {
    if errs.len() > 20 {
        return;
    }
    match (golden, now) {
        (Value::Object(g), Value::Object(n)) => {
            for (k, gv) in g {
                match n.get(k) {
                    Some(nv) => compare(gv, nv, &format!("{at}.{k}"), 0.0, errs),
                    None => errs.push(format!("{at}.{k}: missing")),
                }
            }
        }
        (Value::Array(g), Value::Array(n)) => {
            if g.len() != n.len() {
                errs.push(format!("{at}: {} entries, golden {}", n.len(), g.len()));
                return;
            }
            let s = g.iter().map(max_abs).fold(scale, f64::max);
            for (i, (gv, nv)) in g.iter().zip(n).enumerate() {
                compare(gv, nv, &format!("{at}[{i}]"), s, errs);
            }
        }
        (Value::Number(g), Value::Number(n)) => {
            let (g, n) = (g.as_f64().unwrap(), n.as_f64().unwrap());
            let tol = RTOL * g.abs().max(n.abs()).max(scale);
            if (g - n).abs() > tol {
                errs.push(format!("{at}: {n:e}, golden {g:e}"));
            }
        }
        (g, n) if g == n => {}
        (g, n) => errs.push(format!("{at}: {n}, golden {g}")),
    }
}

/// The largest magnitude of the numbers in `v` (nested arrays included).
fn max_abs(v: &Value) -> f64 {
    match v {
        Value::Number(x) => x.as_f64().unwrap().abs(),
        Value::Array(a) => a.iter().map(max_abs).fold(0.0, f64::max),
        _ => 0.0,
    }
}

fn check(name: &str, now: &Value) {
    let path = golden_dir().join(name);
    if std::env::var_os("DASFA_UPDATE_GOLDEN").is_some() {
        let text = serde_json::to_string_pretty(now).unwrap() + "\n";
        std::fs::write(&path, text).unwrap();
        return;
    }
    let golden: Value = serde_json::from_str(
        &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap();
    let mut errs = Vec::new();
    compare(&golden, now, name, 0.0, &mut errs);
    assert!(
        errs.is_empty(),
        "{name} differs from the golden file:\n{}",
        errs.join("\n")
    );
}

fn json_file(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// What a log holds, without the numbers: per topic its schema name and
/// encoding, message encoding and message count; per metadata record its
/// keys (as `{key: true}`).
fn mcap_outline(path: &Path) -> Value {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.as_ref().unwrap();
    let mut topics = Map::new();
    for (id, ch) in &summary.channels {
        let schema = ch.schema.as_ref().unwrap();
        topics.insert(
            ch.topic.clone(),
            json!({
                "schema": schema.name,
                "schema_encoding": schema.encoding,
                "message_encoding": ch.message_encoding,
                "messages": stats.channel_message_counts.get(id).copied().unwrap_or(0),
            }),
        );
    }
    let mut metadata = Map::new();
    for idx in &summary.metadata_indexes {
        let m = mcap::read::metadata(&bytes, idx).unwrap();
        // keys as an object, so that added keys are allowed
        let keys: Map<String, Value> = m
            .metadata
            .keys()
            .map(|k| (k.clone(), Value::Bool(true)))
            .collect();
        metadata.insert(m.name.clone(), Value::Object(keys));
    }
    let mut topics: Vec<(String, Value)> = topics.into_iter().collect();
    topics.sort_by(|a, b| a.0.cmp(&b.0));
    json!({
        "topics": Value::Object(topics.into_iter().collect()),
        "metadata": Value::Object(metadata),
    })
}

#[test]
fn golden_build_dasfa1_model_json() {
    let out = tempfile::tempdir().unwrap();
    run(&["build", "examples/dasfa1/model.toml"], out.path());
    check(
        "dasfa1_model.json",
        &json_file(&out.path().join("model.json")),
    );
}

#[test]
fn golden_build_dasfa2_model_json() {
    let out = tempfile::tempdir().unwrap();
    run(&["build", "examples/dasfa2/model.toml"], out.path());
    check(
        "dasfa2_model.json",
        &json_file(&out.path().join("model.json")),
    );
}

#[test]
fn golden_linearize_dasfa2_linear_json() {
    let out = tempfile::tempdir().unwrap();
    run(
        &[
            "linearize",
            "examples/dasfa2/model.toml",
            "--angle",
            "array_py=30",
            "--input",
            "torque",
            "--output",
            "attitude",
            "--output",
            "rate@truss_module:120",
        ],
        out.path(),
    );
    check(
        "dasfa2_linear.json",
        &json_file(&out.path().join("linear.json")),
    );
}

/// The README's slew (examples/dasfa2/slew.toml) shortened to 12 s (a
/// 120 s run takes 14 s of CPU in a debug build): the slew starts at 5 s,
/// the controller, drive and node outputs all run, every topic is written.
#[test]
fn golden_simulate_dasfa2_slew_mcap_outline() {
    let out = tempfile::tempdir().unwrap();
    let slew = std::fs::read_to_string(repo().join("examples/dasfa2/slew.toml")).unwrap();
    assert!(slew.contains("duration = 120.0"));
    let scen = out.path().join("slew_12s.toml");
    std::fs::write(&scen, slew.replace("duration = 120.0", "duration = 12.0")).unwrap();
    let log = out.path().join("slew.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_dasfa"))
        .current_dir(repo())
        .args(["simulate", "examples/dasfa2/model.toml", "--scenario"])
        .arg(&scen)
        .args(["--quiet", "-o"])
        .arg(&log)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    check("dasfa2_slew_mcap.json", &mcap_outline(&log));
}
