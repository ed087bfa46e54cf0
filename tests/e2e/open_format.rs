//! The open modal format's error messages (docs/modal-format.md), pinned.

use dasfa_core::io::open::read_open;

const BEAM: &str = r#"{"format": "dasfa-modal", "version": 1,
 "nodes": {"ids": [1, 2], "positions": [[0, 0, 0], [1, 0, 0]]},
 "masses": [{"node": 2, "mass": 2.0}],
 "clamped": [1],
 "modes": {"frequencies_hz": [1.5], "shapes": [[[0,0,0,0,0,0],[0,0.7071067811865476,0,0,0,0]]]}}"#;

fn err_of(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("beam.json");
    std::fs::write(&p, text).unwrap();
    match read_open(&p) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string().replace(&p.display().to_string(), "beam.json"),
    }
}

#[test]
fn nan_in_a_modal_json_says_json_has_no_nan_and_how_to_leave_a_value_out() {
    let tail = "JSON has no NaN or Infinity, and every number in a dasfa-modal file must be finite; \
                leave an unknown optional value out (omit its key, e.g. `modes.damping`) rather than writing NaN or null \
                (Python: `json.dump(..., allow_nan=False)` refuses to write NaN)";
    // what Python's json.dump writes for float('nan') and float('inf')
    let e = err_of(&BEAM.replace("[1.5]", "[NaN]"));
    assert_eq!(
        e,
        format!("beam.json: line 5 column 31: `NaN` is not a JSON number: {tail}")
    );
    let e = err_of(&BEAM.replace("[1, 0, 0]]", "[1, 0, Infinity]]"));
    assert!(e.starts_with("beam.json: line 2 column "), "{e}");
    assert!(
        e.contains(&format!("`Infinity` is not a JSON number: {tail}")),
        "{e}"
    );
    let e = err_of(&BEAM.replace("[1, 0, 0]]", "[1, 0, -Infinity]]"));
    assert!(e.contains("`-Infinity` is not a JSON number"), "{e}");
    // other syntax errors keep serde_json's words
    let e = err_of(&BEAM.replace("[1.5]", "[1.5,]"));
    assert!(!e.contains("NaN"), "{e}");
}

#[test]
fn edges_are_read_written_and_checked_against_the_nodes() {
    let with = BEAM.replace(
        "\"clamped\": [1],",
        "\"clamped\": [1], \"edges\": [[1, 2]],",
    );
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("beam.json");
    std::fs::write(&p, &with).unwrap();
    let d = read_open(&p).unwrap();
    assert_eq!(
        d.edges,
        vec![(dasfa_core::modal::GridId(1), dasfa_core::modal::GridId(2))]
    );
    let q = dir.path().join("again.json");
    dasfa_core::io::open::write_open(&d, &q, false).unwrap();
    assert_eq!(read_open(&q).unwrap().edges, d.edges);
    // without the key: no edges (nodes only)
    std::fs::write(&p, BEAM).unwrap();
    assert!(read_open(&p).unwrap().edges.is_empty());
    assert_eq!(
        err_of(&BEAM.replace(
            "\"clamped\": [1],",
            "\"clamped\": [1], \"edges\": [[1, 3]],"
        )),
        "beam.json: key `edges[0]`: node 3 is not in `nodes.ids`"
    );
    assert_eq!(
        err_of(&BEAM.replace(
            "\"clamped\": [1],",
            "\"clamped\": [1], \"edges\": [[1, 2.5]],"
        )),
        "beam.json: key `edges[0]`: 2.5 is not a node id (a non-negative integer)"
    );
    assert!(err_of(&BEAM.replace(
        "\"clamped\": [1],",
        "\"clamped\": [1], \"edges\": [[1, 2, 3]],"
    ))
    .starts_with("beam.json: key `edges`: has shape"),);
}
