//! Typed specs and the one workflow: every front (a model.toml, a spec with
//! in-memory modal data) gives the same model; error messages pinned
//! exactly (file, line, key path); the angle and reduction rules of
//! `dasfa_core::workflow::Study`.

use std::path::Path;
use std::sync::Arc;

use dasfa_core::assembly::Assembler;
use dasfa_core::io::{read_modal, ModalSource};
use dasfa_core::model::{
    load_model, parse_model, parse_model_spec, ModalInput, ModelDocument, ModelSpec, SpecOrigin,
};
use dasfa_core::sim::parse_scenario;
use dasfa_core::workflow::{AngleGrid, AngleOverride, ReductionArgs, Stage, Study};

fn examples() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples")
}

fn err_of(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("model.toml");
    std::fs::write(&p, text).unwrap();
    let e = load_model(&p).unwrap_err().to_string();
    e.replace(&p.display().to_string(), "model.toml")
}

const CORE: &str = "[model]\nname = \"t\"\n[core]\nmass = 10.0\ninertia = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n";

#[test]
fn malformed_toml_names_the_line_alone() {
    let e = err_of("[model]\nname = \n");
    assert!(e.starts_with("model.toml: line 2: "), "{e}");
    assert!(!e.contains("key ``"), "{e}");
}

#[test]
fn unknown_keys_name_their_table_and_key() {
    assert_eq!(
        err_of(&format!("{CORE}colour = \"red\"\n")),
        "model.toml: line 6: key `core.colour`: in [core]: unknown field `colour`, expected one of `mass`, `center_of_mass`, `inertia`"
    );
    assert_eq!(
        err_of(&format!("colour = 1\n{CORE}")),
        "model.toml: line 1: key `colour`: in the top level: unknown field `colour`, expected one of `model`, `core`, `body`, `appendage`, `reduction`, `linear`, `sweep`"
    );
    // a missing key: the line of its table
    assert_eq!(
        err_of(&CORE.replace("mass = 10.0\n", "")),
        "model.toml: line 3: key `core`: missing field `mass`"
    );
    // keys inside arrays of tables have their lines too
    let e = err_of(&format!(
        "{CORE}\n[[appendage]]\nname = \"a\"\nmodal = \"x.json\"\nclamp_grid = 1\nattach = {{ core = [0.0, 0.0, 0.0] }}\nhinge = {{ axis = [0.0, 0.0, 0.0] }}\n"
    ));
    assert_eq!(
        e,
        "model.toml: line 12: key `appendage[0].hinge.axis`: must be a non-zero vector"
    );
}

#[test]
fn scenario_and_channel_errors_name_file_and_line() {
    let p = Path::new("run.toml");
    let e = parse_scenario(
        "duration = 1.0\n\n[[input]]\nchannel = \"torque_w\"\nprofile = \"constant\"\nvalue = 1.0\n",
        p,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("run.toml: line 4: key `input[0].channel`: "),
        "{e}"
    );
    let e = parse_scenario(
        "duration = 1.0\noutputs = [\"rate@x:1\", \"attitude\"]\n",
        p,
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("run.toml: line 2: key `outputs[1]`: "), "{e}");
    let e = parse_scenario("duration = 1.0\nequations = \"exact\"\n", p)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "run.toml: line 2: key `equations`: `exact`: expected \"full\" or \"paper\""
    );
    // [linear] channel errors, through the study
    let text = std::fs::read_to_string(examples().join("dasfa1/model.toml")).unwrap()
        + "\n[linear]\ninputs = [\"torque\", \"torqu\"]\n";
    let lines = text.lines().count();
    let doc = parse_model(&text, &examples().join("dasfa1/model.toml")).unwrap();
    let e = Study::new(doc)
        .unwrap()
        .linear_config()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!(
            "model.toml: line {lines}: key `linear.inputs[1]`: "
        )),
        "{e}"
    );
}

/// The DASFA 2.0 example with every component's modal data given in memory.
fn in_memory(dir: &Path) -> ModelDocument {
    let spec = in_memory_spec(dir);
    // no base directory: nothing is read from a file any more
    ModelDocument::from_spec(&spec, Path::new("/nonexistent"), SpecOrigin::Memory).unwrap()
}

/// The DASFA 2.0 example's spec with every `modal` read into memory.
fn in_memory_spec(dir: &Path) -> ModelSpec {
    let text = std::fs::read_to_string(dir.join("model.toml")).unwrap();
    let (mut spec, _) = parse_model_spec(&text, &dir.join("model.toml")).unwrap();
    let load = |m: &mut Option<ModalInput>| {
        let Some(ModalInput::File(f)) = m else {
            panic!("a file source")
        };
        let data = read_modal(&ModalSource {
            path: dir.join(&f.path),
            ..Default::default()
        })
        .unwrap();
        *m = Some(ModalInput::Memory(Arc::new(data)));
    };
    load(&mut spec.body.as_mut().unwrap().modal);
    for a in &mut spec.appendage {
        load(&mut a.modal);
    }
    spec
}

/// Validation remembers what it derives from an in-memory ModalData object
/// (model/memo.rs): a second build from the same objects must be the first
/// one exactly, a changed criterion must be selected anew, and errors must
/// still be found.
#[test]
fn a_second_build_from_the_same_modal_data_objects_is_the_first() {
    let dir = examples().join("dasfa2");
    let mut spec = in_memory_spec(&dir);
    let nowhere = Path::new("/nonexistent");
    let build = |spec: &ModelSpec| ModelDocument::from_spec(spec, nowhere, SpecOrigin::Memory);
    let json = |d: &ModelDocument| serde_json::to_string(&d.spacecraft).unwrap();
    let first = build(&spec).unwrap();
    let again = build(&spec).unwrap();
    assert_eq!(json(&first), json(&again));
    let m = |d: ModelDocument| {
        let study = Study::new(d).unwrap();
        let angles = study.angles(Stage::Build, &[]).unwrap();
        study.at_angles(&angles).unwrap()
    };
    let from_file = Assembler::new(&load_model(&dir.join("model.toml")).unwrap().spacecraft)
        .unwrap()
        .assemble()
        .unwrap();
    let (ma, mb) = (m(first), m(again));
    assert_eq!(ma.mass_matrix, mb.mass_matrix);
    assert_eq!(ma.mass_matrix, from_file.mass_matrix);
    assert_eq!(ma.stiffness_matrix, mb.stiffness_matrix);

    // the same objects under another criterion: selected anew
    let kept = |d: &ModelDocument| d.spacecraft.appendages[0].data.n_modes();
    let before = kept(&build(&spec).unwrap());
    spec.appendage[0].modes.as_mut().unwrap().max_frequency_hz = Some(10.0);
    let fewer = build(&spec).unwrap();
    assert!(kept(&fewer) < before, "{} vs {before}", kept(&fewer));
    let f = &fewer.spacecraft.appendages[0].data.frequencies_hz;
    assert!(f.iter().all(|f| *f <= 10.0), "{f:?}");
    // a target the modes cannot reach, on data whose selection is remembered
    spec.appendage[1].modes.as_mut().unwrap().completeness = Some(toml::Value::Float(0.999_999_9));
    let e = build(&spec).unwrap_err().to_string();
    assert!(e.contains("appendage[1].modes"), "{e}");
    // a grid that is not clamped, on data whose clamp grid was checked
    spec.appendage[1].modes.as_mut().unwrap().completeness = None;
    spec.appendage[1].clamp_grid = 2;
    let e = build(&spec).unwrap_err().to_string();
    assert!(e.contains("appendage[1].clamp_grid"), "{e}");
}

#[test]
fn in_memory_modal_data_gives_the_file_model() {
    let dir = examples().join("dasfa2");
    let a = load_model(&dir.join("model.toml")).unwrap();
    let b = in_memory(&dir);
    let ma = Assembler::new(&a.spacecraft).unwrap().assemble().unwrap();
    let mb = Assembler::new(&b.spacecraft).unwrap().assemble().unwrap();
    assert_eq!(ma.dof_names, mb.dof_names);
    assert_eq!(ma.mass_matrix, mb.mass_matrix);
    assert_eq!(ma.stiffness_matrix, mb.stiffness_matrix);
    assert_eq!(ma.damping_matrix, mb.damping_matrix);
    // a key error of an in-memory spec names the key path alone
    let text = std::fs::read_to_string(dir.join("model.toml")).unwrap();
    let (mut spec, _) = parse_model_spec(&text, &dir.join("model.toml")).unwrap();
    spec.appendage[1].clamp_grid = 999_999;
    spec.appendage[1].modal = Some(ModalInput::Memory(Arc::new(
        a.spacecraft.appendages[1].data.clone(),
    )));
    let e = ModelDocument::from_spec(&spec, &dir, SpecOrigin::Memory)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("key `appendage[1].clamp_grid`: grid 999999 is not in "),
        "{e}"
    );
}

#[test]
fn one_angle_rule() {
    let path = examples().join("dasfa2/model.toml");
    let text =
        std::fs::read_to_string(&path).unwrap() + "\n[linear]\nangles = { array_py = 45.0 }\n";
    let study = Study::new(parse_model(&text, &path).unwrap()).unwrap();
    let i = study.spacecraft().appendage_index("array_py").unwrap();
    let deg = |a: &[f64]| a[i].to_degrees();
    // hinge angle_deg (30) for the model, [linear].angles for a linear model
    assert!((deg(&study.angles(Stage::Build, &[]).unwrap()) - 30.0).abs() < 1e-12);
    assert!((deg(&study.angles(Stage::Linearize, &[]).unwrap()) - 45.0).abs() < 1e-12);
    // an explicit override wins over both
    let o: AngleOverride = "array_py=10".parse().unwrap();
    for stage in [Stage::Build, Stage::Linearize] {
        let a = study.angles(stage, std::slice::from_ref(&o)).unwrap();
        assert!((deg(&a) - 10.0).abs() < 1e-12);
    }
    let bad: AngleOverride = "nosuch=3".parse().unwrap();
    let e = study.angles(Stage::Build, &[bad]).unwrap_err().to_string();
    assert!(e.contains("no appendage named `nosuch`"), "{e}");
    // build's linear model is the linearize one
    let built = study.build(&[]).unwrap();
    let lin = built.linear.unwrap();
    assert!((deg(&lin.angles) - 45.0).abs() < 1e-12);
    assert!((deg(&built.model.angles) - 30.0).abs() < 1e-12);
}

#[test]
fn angle_grids_are_the_tensor_product_first_slowest() {
    let path = examples().join("dasfa2/model.toml");
    let study = Study::load(&path).unwrap();
    let sc = study.spacecraft();
    let names: Vec<&str> = sc.appendages.iter().map(|a| a.name.as_str()).collect();
    assert!(names.len() >= 2, "{names:?}");
    let defaults = sc.default_angles();
    let g0: AngleGrid = format!("{}=0:90:45", names[0]).parse().unwrap();
    let g1: AngleGrid = format!("{}=10,20", names[1]).parse().unwrap();
    let sets = study.angle_grid(&[g0.clone(), g1.clone()]).unwrap();
    assert_eq!(sets.len(), 6);
    let deg = |x: f64| x.to_degrees();
    let want = [
        (0.0, 10.0),
        (0.0, 20.0),
        (45.0, 10.0),
        (45.0, 20.0),
        (90.0, 10.0),
        (90.0, 20.0),
    ];
    for (s, (a, b)) in sets.iter().zip(want) {
        assert!(
            (deg(s[0]) - a).abs() < 1e-12 && (deg(s[1]) - b).abs() < 1e-12,
            "{s:?}"
        );
        assert_eq!(s[2..], defaults[2..]);
    }
    assert_eq!(study.angle_grid(&[]).unwrap(), vec![defaults]);
    let e = study.angle_grid(&[g0.clone(), g0]).unwrap_err().to_string();
    assert!(e.contains("has two grids"), "{e}");
    let bad: AngleGrid = "nosuch=1".parse().unwrap();
    let e = study.angle_grid(&[bad]).unwrap_err().to_string();
    assert!(e.contains("no appendage named `nosuch`"), "{e}");
}

#[test]
fn a_study_through_bytes_is_the_same_study() {
    for ex in ["dasfa1", "dasfa2"] {
        let study = Study::load(&examples().join(ex).join("model.toml")).unwrap();
        let bytes = study.to_bytes();
        let back = Study::from_bytes(&bytes).unwrap();
        // model.json (with the [reduction] / [linear] results) equal to the last bit
        assert_eq!(
            back.build(&[]).unwrap().json,
            study.build(&[]).unwrap().json,
            "{ex}"
        );
        assert_eq!(back.origin().path(), study.origin().path());
        assert!(
            back.to_bytes() == bytes,
            "{ex}: a second round trip changes nothing"
        );
    }
    let e = Study::from_bytes(b"{}").unwrap_err().to_string();
    assert!(e.contains("not a serialised dasfa study"), "{e}");
    let study = Study::load(&examples().join("dasfa1/model.toml")).unwrap();
    let text = String::from_utf8(study.to_bytes()).unwrap();
    let e = Study::from_bytes(
        text.replacen("dasfa-study-1", "dasfa-study-0", 1)
            .as_bytes(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("this dasfa reads `dasfa-study-1`"), "{e}");
    // sizes that do not match the values are refused, not trusted
    let bad = text.replacen("\"n_modes\":", "\"n_modes\":1", 1);
    assert_ne!(bad, text);
    let e = Study::from_bytes(bad.as_bytes()).unwrap_err().to_string();
    assert!(e.contains("mode shapes:"), "{e}");
}

#[test]
fn reduction_arguments_keep_the_tables_other_keys() {
    let path = examples().join("dasfa2/model.toml");
    let text = std::fs::read_to_string(&path).unwrap()
        + "\n[reduction]\nmethod = \"subsystem_balanced\"\ntolerance = 1e-3\nresidualize = true\ncluster_tolerance = 0.05\n";
    let study = Study::new(parse_model(&text, &path).unwrap()).unwrap();
    // --order N replaces tolerance, keeps residualize and cluster_tolerance
    let s = study
        .reduction_spec(&ReductionArgs {
            order: Some(20),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(s.cut, dasfa_core::reduction::Cut::Order(20));
    assert!(s.residualize);
    assert_eq!(s.cluster_tolerance, Some(0.05));
    // another method: the file's cluster_tolerance does not apply
    let s = study
        .reduction_spec(&ReductionArgs {
            method: Some("balanced".into()),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(s.cluster_tolerance, None);
    assert!(s.residualize);
    assert_eq!(s.cut, dasfa_core::reduction::Cut::Tolerance(1e-3));
    // an argument's error names the key alone; a file key's names its line
    let e = study
        .reduction_spec(&ReductionArgs {
            tolerance: Some(2.0),
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "key `reduction.tolerance`: is 2, expected a relative value in (0, 1)"
    );
}
