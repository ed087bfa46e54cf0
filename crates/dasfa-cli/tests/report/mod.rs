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
