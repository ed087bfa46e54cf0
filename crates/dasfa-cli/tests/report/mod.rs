//! `dasfa report` run as a user would (the browser test of the page itself
//! is crates/dasfa-py/tests/test_report_browser.py).

use std::path::{Path, PathBuf};
use std::process::Command;

fn dasfa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dasfa"))
}

fn model(m: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{m}/model.toml"))
}

#[test]
fn report_writes_one_self_contained_html_and_the_figures() {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("r/report.html");
    let figs = dir.path().join("figs");
    let o = dasfa()
        .arg("report")
        .arg(model("dasfa1"))
        .arg("-o")
        .arg(&html)
        .arg("--figures")
        .arg(&figs)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&html).unwrap();
    for id in [
        "spacecraft",
        "components",
        "system-modes",
        "frequency-response",
        "canvas3d",
        "mode-table",
        "dasfa-data",
    ] {
        assert!(text.contains(&format!("id=\"{id}\"")), "{id}");
    }
    // nothing loaded from elsewhere: no external script, style or image
    // (the SVG namespace is a name, not a fetch)
    let bare = text.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    for w in ["<script src", "<link ", "http://", "https://", "<img "] {
        assert!(!bare.contains(w), "{w}");
    }
    // one SVG per plot, each also inline in the page
    let n = std::fs::read_dir(&figs).unwrap().count();
    assert!(n > 10, "{n}");
    assert_eq!(text.matches("<figure class=\"plot\"").count(), n);
}

/// A model with a driven array gets the Campbell panel: the tracked
/// branches over a whole turn, with units and a legend, and the numbers in
/// the data block; dasfa1 (fixed hinges only) has none.
#[test]
fn a_rotating_array_gets_a_campbell_diagram() {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("report.html");
    let figs = dir.path().join("figs");
    let o = dasfa()
        .arg("report")
        .arg(model("dasfa2"))
        .arg("-o")
        .arg(&html)
        .arg("--figures")
        .arg(&figs)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&html).unwrap();
    assert!(text.contains("id=\"campbell\""));
    assert!(text.contains("href=\"#campbell\""));
    let svg = std::fs::read_to_string(figs.join("campbell-array_py.svg")).unwrap();
    for w in [
        "frequency [Hz]",
        "array_py hinge angle [deg]",
        "branch 1 (",
        "branch 8 (",
    ] {
        assert!(svg.contains(w), "{w}");
    }
    let start = text.find("id=\"dasfa-data\">").unwrap() + "id=\"dasfa-data\">".len();
    let end = start + text[start..].find("</script>").unwrap();
    let data: serde_json::Value =
        serde_json::from_str(&text[start..end].replace("<\\/", "</")).unwrap();
    let c = &data["campbell"];
    assert_eq!(c["appendage"], "array_py");
    let angles = c["angles_deg"].as_array().unwrap();
    assert_eq!(angles.len(), 25);
    assert_eq!(angles[24].as_f64(), Some(360.0));
    let f = c["frequencies_hz"].as_array().unwrap();
    assert_eq!(f.len(), 25);
    // a whole turn comes back to the start: the same frequencies at 0 and 360 deg
    let sorted = |v: &serde_json::Value| {
        let mut x: Vec<f64> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|y| y.as_f64().unwrap())
            .collect();
        x.sort_by(f64::total_cmp);
        x
    };
    for (a, b) in sorted(&f[0]).iter().zip(sorted(&f[24])) {
        assert!((a - b).abs() <= 1e-9 * a, "{a} vs {b}");
    }

    let o = dasfa()
        .arg("report")
        .arg(model("dasfa1"))
        .arg("-o")
        .arg(dir.path().join("d1.html"))
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success());
    let text = std::fs::read_to_string(dir.path().join("d1.html")).unwrap();
    assert!(!text.contains("id=\"campbell\""));
}

#[test]
fn a_missing_log_is_an_error_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("report.html");
    let o = dasfa()
        .arg("report")
        .arg(model("dasfa1"))
        .arg("--log")
        .arg(dir.path().join("nope.mcap"))
        .arg("-o")
        .arg(&html)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.mcap"));
    assert!(!html.exists());
    // an output path that is a directory is refused before the work
    let o = dasfa()
        .arg("report")
        .arg(model("dasfa1"))
        .arg("-o")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is a directory"));
}
