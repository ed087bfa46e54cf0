//! The FMU writer (`dasfa fmu`, Python's `Model.export_fmu`): the zip
//! archive of modelDescription.xml, `binaries/linux64/<id>.so` (this
//! crate's cdylib, found beside the executable, [`find_library`]) and
//! `resources/` (the built spacecraft in SI as a model.toml with open-format
//! modal files of the kept modes, and `plant.json`: the inputs, outputs and
//! parameter start values).

use std::collections::BTreeMap;
use std::hash::{Hash, Hasher};
use std::io::Write;
use std::path::{Path, PathBuf};

use dasfa_core::assembly::Assembler;
use dasfa_core::error::{Error, Result};
use dasfa_core::io::open::write_open;
use dasfa_core::model::{HingeKind, Mount, Reference, Spacecraft};
use dasfa_core::sim::{Plant, Scenario, PD_ACTUATORS, PD_SENSORS};
use quick_xml::escape::escape;
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::variables::{variables, Causality, Variable, UNITS};

/// The `format` of resources/plant.json.
pub const PLANT_FORMAT: &str = "dasfa-fmu";
/// Its version.
pub const PLANT_VERSION: u32 = 1;
/// The file name of the FMU library `cargo build` writes beside `dasfa`.
pub const LIBRARY_FILE: &str = "libdasfa_fmu.so";
/// The environment variable naming the FMU library explicitly.
pub const LIBRARY_ENV: &str = "DASFA_FMU_LIBRARY";

/// resources/plant.json: what the library needs beside the model.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantFile {
    /// [`PLANT_FORMAT`].
    pub format: String,
    /// [`PLANT_VERSION`].
    pub version: u32,
    /// The FMU's guid (modelDescription.xml's).
    pub guid: String,
    /// Input channel names, value references `0..`.
    pub inputs: Vec<String>,
    /// Output sensor names, value references after the inputs.
    pub outputs: Vec<String>,
    /// Parameter start values by name.
    pub parameters: BTreeMap<String, f64>,
}

/// What goes into an FMU besides the model.
#[derive(Debug, Clone)]
pub struct FmuOptions {
    /// Input channels (actuator names of `dasfa_core::sim::Controller`).
    pub inputs: Vec<String>,
    /// Output sensors (its sensor names).
    pub outputs: Vec<String>,
    /// The parameters' start values: initial state, integrator, equations.
    pub defaults: Scenario,
}

impl FmuOptions {
    /// Torques about `O` in, attitude, body rate and the hinge angle and
    /// rate of every free or driven hinge out; `defaults` as given.
    pub fn standard(sc: &Spacecraft, defaults: Scenario) -> FmuOptions {
        let mut outputs: Vec<String> = PD_SENSORS.iter().map(|s| s.to_string()).collect();
        for a in sc.appendages.iter().filter(|a| a.hinge.is_dof()) {
            outputs.push(format!("hinge_angle:{}", a.name));
            outputs.push(format!("hinge_rate:{}", a.name));
        }
        FmuOptions {
            inputs: PD_ACTUATORS.iter().map(|s| s.to_string()).collect(),
            outputs,
            defaults,
        }
    }
}

/// The spacecraft `sc` as files that rebuild it: a model.toml in SI whose
/// components read `<name>.json` open-format files of their kept modes
/// (so no mode selection runs again), and those files.
pub fn portable_model(sc: &Spacecraft) -> Result<Vec<(String, Vec<u8>)>> {
    let dir = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
    let mut files = Vec::new();
    let mut modal = |file: String, data: &dasfa_core::modal::ModalData| -> Result<String> {
        let p = dir.path().join(&file);
        write_open(data, &p, false)?;
        files.push((
            file.clone(),
            std::fs::read(&p).map_err(|e| Error::io(&p, e))?,
        ));
        Ok(file)
    };
    let v3 = |v: &nalgebra::Vector3<f64>| json!([v.x, v.y, v.z]);
    let m3 = |m: &nalgebra::Matrix3<f64>| {
        json!((0..3)
            .map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
            .collect::<Vec<_>>())
    };
    let reference = match sc.reference {
        Reference::CenterOfMass => json!("center_of_mass"),
        Reference::Point(p) => v3(&p),
    };
    let mut doc = json!({
        "model": {
            "name": sc.name,
            "units": { "length": "m", "mass": "kg" },
            "hinge_rotation": sc.hinge_rotation,
            "reference": reference,
        },
        "core": {
            "mass": sc.core.mass,
            "center_of_mass": v3(&sc.core.center_of_mass),
            "inertia": m3(&sc.core.inertia),
        },
    });
    if let Some(b) = &sc.body {
        let file = modal("body.json".into(), &b.data)?;
        doc["body"] = json!({
            "name": b.name,
            "modal": file,
            "interface_grid": b.interface.0,
            "damping": b.damping,
        });
    }
    let mut apps = Vec::new();
    for (i, a) in sc.appendages.iter().enumerate() {
        let file = modal(format!("appendage_{i}.json"), &a.data)?;
        let attach = match a.mount {
            Mount::Core(p) => json!({ "core": v3(&p) }),
            Mount::BodyGrid(g) => json!({ "body_grid": g.0 }),
        };
        let h = &a.hinge;
        let mut hinge = json!({
            "axis": v3(&h.axis),
            "kind": h.kind.name(),
            "angle_deg": h.angle.to_degrees(),
        });
        if h.kind != HingeKind::Fixed {
            hinge["stiffness"] = json!(h.stiffness);
            hinge["damping"] = json!(h.damping);
        }
        if h.kind == HingeKind::Driven {
            hinge["rate_deg_s"] = json!(h.rate.to_degrees());
        }
        apps.push(json!({
            "name": a.name,
            "modal": file,
            "clamp_grid": a.clamp.0,
            "attach": attach,
            "orientation": { "dcm": m3(&a.R_BA0) },
            "hinge": hinge,
            "damping": a.damping,
        }));
    }
    if !apps.is_empty() {
        doc["appendage"] = json!(apps);
    }
    let text = toml::to_string(&doc)
        .map_err(|e| Error::invalid("FMU resources/model.toml", e.to_string()))?;
    let head = format!(
        "# {} as dasfa fmu wrote it: SI, the kept modes of each component in its .json file.\n",
        sc.name
    );
    files.insert(0, ("model.toml".into(), (head + &text).into_bytes()));
    Ok(files)
}

/// A C identifier from the model name (the FMU's `modelIdentifier`).
pub fn model_identifier(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if !s.starts_with(|c: char| c.is_ascii_alphabetic()) {
        s.insert_str(0, "dasfa_");
    }
    s
}

/// modelDescription.xml of an FMU of `sc` with variables `vars`.
pub fn model_description(sc: &Spacecraft, guid: &str, vars: &[Variable]) -> String {
    let e = |s: &str| escape(s).into_owned();
    let id = model_identifier(&sc.name);
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str(&format!(
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{}\" guid=\"{}\" description=\"{}\" generationTool=\"dasfa {}\" variableNamingConvention=\"flat\" numberOfEventIndicators=\"0\">\n",
        e(&sc.name),
        e(guid),
        e("nonlinear flexible-spacecraft plant (dasfa, docs/fmu.md)"),
        env!("CARGO_PKG_VERSION"),
    ));
    x.push_str(&format!(
        "  <CoSimulation modelIdentifier=\"{id}\" canHandleVariableCommunicationStepSize=\"true\" canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"false\" canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"false\"/>\n"
    ));
    x.push_str("  <UnitDefinitions>\n");
    for (name, [kg, m, s, rad]) in UNITS {
        let mut base = String::new();
        for (k, v) in [("kg", kg), ("m", m), ("s", s), ("rad", rad)] {
            if v != 0 {
                base.push_str(&format!(" {k}=\"{v}\""));
            }
        }
        x.push_str(&format!(
            "    <Unit name=\"{}\"><BaseUnit{base}/></Unit>\n",
            e(name)
        ));
    }
    x.push_str("  </UnitDefinitions>\n");
    x.push_str("  <LogCategories>\n    <Category name=\"logStatusError\" description=\"every error, with what was wrong\"/>\n  </LogCategories>\n");
    x.push_str("  <DefaultExperiment startTime=\"0\" stepSize=\"0.01\"/>\n");
    x.push_str("  <ModelVariables>\n");
    for (vr, v) in vars.iter().enumerate() {
        let (causality, variability, initial) = match v.causality {
            Causality::Input => ("input", "continuous", ""),
            Causality::Output => ("output", "continuous", ""),
            Causality::Parameter => ("parameter", "fixed", " initial=\"exact\""),
        };
        let unit = v
            .unit
            .filter(|_| !v.integer)
            .map(|u| format!(" unit=\"{}\"", e(u)))
            .unwrap_or_default();
        let start = match v.causality {
            Causality::Output => String::new(),
            _ if v.integer => format!(" start=\"{}\"", v.start as i64),
            _ => format!(" start=\"{:?}\"", v.start),
        };
        let ty = if v.integer { "Integer" } else { "Real" };
        x.push_str(&format!(
            "    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"{causality}\" variability=\"{variability}\"{initial}><{ty}{unit}{start}/></ScalarVariable>\n",
            e(&v.name),
            e(&v.description),
        ));
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    let outputs: Vec<(usize, &Variable)> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .collect();
    if !outputs.is_empty() {
        let inputs: Vec<String> = vars
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Input)
            .map(|(i, _)| (i + 1).to_string())
            .collect();
        x.push_str("    <Outputs>\n");
        for (i, v) in &outputs {
            let deps = if v.feedthrough {
                inputs.join(" ")
            } else {
                String::new()
            };
            x.push_str(&format!(
                "      <Unknown index=\"{}\" dependencies=\"{deps}\"/>\n",
                i + 1
            ));
        }
        x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
        for (i, _) in &outputs {
            x.push_str(&format!("      <Unknown index=\"{}\"/>\n", i + 1));
        }
        x.push_str("    </InitialUnknowns>\n");
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// The FMU library: `$DASFA_FMU_LIBRARY`, else [`LIBRARY_FILE`] beside the
/// running executable or one directory up (a test binary in `target/*/deps`),
/// else beside a `dasfa` executable on `PATH` (the Python module).
pub fn find_library() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os(LIBRARY_ENV) {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(Error::invalid(
                LIBRARY_ENV,
                format!("{} is not a file", p.display()),
            ))
        };
    }
    let exe = std::env::current_exe().map_err(|e| Error::io("the running executable", e))?;
    let mut dirs: Vec<PathBuf> = exe
        .ancestors()
        .skip(1)
        .take(2)
        .map(Path::to_path_buf)
        .collect();
    if let Some(path) = std::env::var_os("PATH") {
        dirs.extend(std::env::split_paths(&path).filter(|d| d.join("dasfa").is_file()));
    }
    let mut tried = Vec::new();
    for dir in dirs {
        let p = dir.join(LIBRARY_FILE);
        if p.is_file() {
            return Ok(p);
        }
        tried.push(p.display().to_string());
    }
    Err(Error::invalid(
        "FMU library",
        format!(
            "{LIBRARY_FILE} not found (looked at {}): it ships beside the dasfa executable (cargo build builds it there), or set {LIBRARY_ENV}",
            tried.join(", ")
        ),
    ))
}

/// The FMU of `asm`'s spacecraft with `opts`, its library `library` (the
/// bytes of [`LIBRARY_FILE`]), as zip bytes. The inputs, outputs and
/// parameter defaults are checked by building the plant once.
pub fn fmu_bytes(asm: &Assembler, opts: &FmuOptions, library: &[u8]) -> Result<Vec<u8>> {
    let sc = &asm.spacecraft;
    Plant::new(asm, &opts.defaults, &opts.inputs, &opts.outputs)?;
    let vars = variables(sc, &opts.inputs, &opts.outputs, &opts.defaults);
    let model = portable_model(sc)?;
    let mut h = std::collections::hash_map::DefaultHasher::new();
    model.hash(&mut h);
    for v in &vars {
        (&v.name, v.start.to_bits()).hash(&mut h);
    }
    let a = h.finish();
    library.len().hash(&mut h);
    let b = h.finish();
    let guid = format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    );
    let plant = PlantFile {
        format: PLANT_FORMAT.into(),
        version: PLANT_VERSION,
        guid: guid.clone(),
        inputs: opts.inputs.clone(),
        outputs: opts.outputs.clone(),
        parameters: vars
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
            .map(|v| (v.name.clone(), v.start))
            .collect(),
    };
    let plant_json = serde_json::to_vec_pretty(&plant)
        .map_err(|e| Error::invalid("FMU resources/plant.json", e.to_string()))?;
    let xml = model_description(sc, &guid, &vars);
    let id = model_identifier(&sc.name);
    let zerr = |e: zip::result::ZipError| Error::invalid("FMU archive", e.to_string());
    let mut zw = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opt = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let put = |zw: &mut zip::ZipWriter<_>, name: &str, bytes: &[u8], mode: u32| -> Result<()> {
        zw.start_file(name, opt.unix_permissions(mode))
            .map_err(zerr)?;
        zw.write_all(bytes)
            .map_err(|e| Error::invalid("FMU archive", e.to_string()))
    };
    put(&mut zw, "modelDescription.xml", xml.as_bytes(), 0o644)?;
    put(
        &mut zw,
        &format!("binaries/linux64/{id}.so"),
        library,
        0o755,
    )?;
    put(&mut zw, "resources/plant.json", &plant_json, 0o644)?;
    for (name, bytes) in &model {
        put(&mut zw, &format!("resources/{name}"), bytes, 0o644)?;
    }
    Ok(zw.finish().map_err(zerr)?.into_inner())
}

/// Write the FMU of `asm`'s spacecraft with `opts` to `path` atomically,
/// with the library found by [`find_library`].
pub fn write_fmu(path: &Path, asm: &Assembler, opts: &FmuOptions) -> Result<()> {
    let lib = find_library()?;
    let library = std::fs::read(&lib).map_err(|e| Error::io(&lib, e))?;
    let bytes = fmu_bytes(asm, opts, &library)?;
    dasfa_core::io::write_atomic(path, |w| w.write_all(&bytes))
}
