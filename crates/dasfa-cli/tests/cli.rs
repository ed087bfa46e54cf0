//! The `dasfa` command line, run as a user would.

use std::path::Path;
use std::process::Command;

fn dasfa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dasfa"))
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
    let o = dasfa()
        .arg("build")
        .arg(dir.path().join("model.toml"))
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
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
    let o = dasfa()
        .arg("build")
        .arg(&model)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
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
    let o = dasfa()
        .arg("build")
        .arg(&model)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr.contains("9999"), "{stderr}");
    // a bad key is an error naming it
    std::fs::write(&model, text.replace("order = 26", "ordr = 26")).unwrap();
    let o = dasfa()
        .arg("build")
        .arg(&model)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr.contains("reduction.ordr"), "{stderr}");
}
