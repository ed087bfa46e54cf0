//! The FMI 2.0 Co-Simulation C API (signatures of the standard's
//! `fmi2FunctionTypes.h`). Every entry point catches panics: an error or a
//! panic goes to the host's logger with what was wrong and returns
//! `fmi2Error`; the host keeps running. Unsupported functions (FMU state,
//! directional derivatives, input derivatives, asynchronous steps) return
//! `fmi2Error` with a message saying so.
#![allow(non_snake_case, non_camel_case_types, clippy::missing_safety_doc)]

use std::collections::HashMap;
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use dasfa_core::assembly::Assembler;
use dasfa_core::sim::Plant;
use dasfa_core::workflow::Study;

use crate::export::{PlantFile, PLANT_FORMAT, PLANT_VERSION};
use crate::variables::{scenario_of, variables, Causality, Variable};

type fmi2Status = c_int;
const OK: fmi2Status = 0;
const ERROR: fmi2Status = 3;
type fmi2Component = *mut c_void;
type fmi2String = *const c_char;
type fmi2Boolean = c_int;
type fmi2Real = f64;
type fmi2Integer = c_int;
type fmi2ValueReference = c_uint;
const CO_SIMULATION: c_int = 1;

/// `fmi2CallbackLogger`: variadic in C, the message a printf format. The
/// message is passed as the format with `%` written `%%` and no arguments
/// (hosts that print the format as it is, such as FMPy, then show it as well).
type Logger =
    unsafe extern "C" fn(*mut c_void, fmi2String, fmi2Status, fmi2String, fmi2String, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct fmi2CallbackFunctions {
    logger: Option<Logger>,
    allocateMemory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    freeMemory: Option<unsafe extern "C" fn(*mut c_void)>,
    stepFinished: Option<unsafe extern "C" fn(*mut c_void, fmi2Status)>,
    componentEnvironment: *mut c_void,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Instantiated,
    Initialization,
    Stepping,
    Terminated,
}

/// One FMU instance.
struct Instance {
    name: CString,
    logger: Option<Logger>,
    env: *mut c_void,
    asm: Arc<Assembler>,
    vars: Vec<Variable>,
    starts: Vec<f64>,
    values: Vec<f64>,
    mode: Mode,
    rtol_override: Option<f64>,
    plant: Option<Plant>,
    /// The parameter values and tolerance `plant` was built with.
    plant_key: Vec<f64>,
    outputs_fresh: bool,
    n_inputs: usize,
    n_outputs: usize,
}

/// Assemblers already loaded, by FMU guid (one per model, shared by instances).
fn cache() -> &'static Mutex<HashMap<String, Arc<Assembler>>> {
    static C: OnceLock<Mutex<HashMap<String, Arc<Assembler>>>> = OnceLock::new();
    C.get_or_init(|| Mutex::new(HashMap::new()))
}

fn log_to(logger: Option<Logger>, env: *mut c_void, name: &CStr, status: fmi2Status, msg: &str) {
    if let Some(l) = logger {
        let m = CString::new(msg.replace('\0', " ").replace('%', "%%")).unwrap_or_default();
        let cat = if status == OK {
            c"logAll"
        } else {
            c"logStatusError"
        };
        // SAFETY: the host's logger with a format that has no conversions.
        unsafe { l(env, name.as_ptr(), status, cat.as_ptr(), m.as_ptr()) };
    }
}

/// `fmuResourceLocation` (a `file:` URI) as a path.
fn resource_dir(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file://localhost")
        .or_else(|| uri.strip_prefix("file://"))
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| format!("fmuResourceLocation `{uri}`: expected a file: URI"))?;
    let mut bytes = Vec::new();
    let b = rest.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            let hex = std::str::from_utf8(&b[i + 1..i + 3]).unwrap_or("");
            if let Ok(v) = u8::from_str_radix(hex, 16) {
                bytes.push(v);
                i += 3;
                continue;
            }
        }
        bytes.push(b[i]);
        i += 1;
    }
    Ok(PathBuf::from(String::from_utf8_lossy(&bytes).into_owned()))
}

fn load(dir: &Path, guid: &str) -> Result<(PlantFile, Arc<Assembler>), String> {
    let pj = dir.join("plant.json");
    let text = std::fs::read_to_string(&pj).map_err(|e| format!("{}: {e}", pj.display()))?;
    let plant: PlantFile =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", pj.display()))?;
    if plant.format != PLANT_FORMAT || plant.version != PLANT_VERSION {
        return Err(format!(
            "{}: format {} version {}, expected {PLANT_FORMAT} version {PLANT_VERSION}",
            pj.display(),
            plant.format,
            plant.version
        ));
    }
    if plant.guid != guid {
        return Err(format!(
            "fmuGUID {guid} is not this FMU's ({}): modelDescription.xml and resources/ do not match",
            plant.guid
        ));
    }
    let mut c = cache()
        .lock()
        .map_err(|_| "model cache poisoned".to_string())?;
    if let Some(a) = c.get(guid) {
        return Ok((plant, a.clone()));
    }
    let study = Study::load(&dir.join("model.toml")).map_err(|e| e.to_string())?;
    let asm = study.assembler().clone();
    c.insert(guid.to_string(), asm.clone());
    Ok((plant, asm))
}

unsafe fn cstr<'a>(p: fmi2String, what: &str) -> Result<&'a str, String> {
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    // SAFETY: the host passes a NUL-terminated string.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map_err(|_| format!("{what} is not UTF-8"))
}

unsafe fn instantiate(
    name: fmi2String,
    kind: c_int,
    guid: fmi2String,
    resources: fmi2String,
    functions: *const fmi2CallbackFunctions,
) -> Result<Box<Instance>, String> {
    let name = unsafe { cstr(name, "instanceName") }?;
    if kind != CO_SIMULATION {
        return Err(format!(
            "fmuType {kind}: this FMU supports Co-Simulation (1) only"
        ));
    }
    let guid = unsafe { cstr(guid, "fmuGUID") }?;
    let res = unsafe { cstr(resources, "fmuResourceLocation") }?;
    let dir = resource_dir(res)?;
    let (plant, asm) = load(&dir, guid)?;
    let (logger, env) = if functions.is_null() {
        (None, std::ptr::null_mut())
    } else {
        // SAFETY: non-null pointer to the host's callback struct.
        let f = unsafe { &*functions };
        (f.logger, f.componentEnvironment)
    };
    let defaults = dasfa_core::sim::Scenario::new(1.0);
    let mut vars = variables(&asm.spacecraft, &plant.inputs, &plant.outputs, &defaults);
    for v in vars.iter_mut() {
        if let Some(x) = plant.parameters.get(&v.name) {
            v.start = *x;
        }
    }
    let starts: Vec<f64> = vars.iter().map(|v| v.start).collect();
    Ok(Box::new(Instance {
        name: CString::new(name).unwrap_or_default(),
        logger,
        env,
        asm,
        n_inputs: plant.inputs.len(),
        n_outputs: plant.outputs.len(),
        values: starts.clone(),
        starts,
        vars,
        mode: Mode::Instantiated,
        rtol_override: None,
        plant: None,
        plant_key: Vec::new(),
        outputs_fresh: false,
    }))
}

impl Instance {
    fn log(&self, status: fmi2Status, msg: &str) {
        log_to(self.logger, self.env, &self.name, status, msg);
    }

    /// The parameter values and tolerance a plant is built from.
    fn key(&self) -> Vec<f64> {
        let mut k: Vec<f64> = (self.vars.iter().zip(&self.values))
            .filter(|(v, _)| v.causality == Causality::Parameter)
            .map(|(_, x)| *x)
            .collect();
        k.push(self.rtol_override.unwrap_or(f64::NAN));
        k
    }

    /// Build the plant from the parameters.
    fn build(&mut self, key: Vec<f64>) -> Result<(), String> {
        self.plant = None;
        let sc = &self.asm.spacecraft;
        let mut s = scenario_of(sc, &self.vars, &self.values).map_err(|e| e.to_string())?;
        if let Some(r) = self.rtol_override {
            if let dasfa_core::sim::Integrator::Dopri5 { rtol, .. }
            | dasfa_core::sim::Integrator::Rosw { rtol, .. }
            | dasfa_core::sim::Integrator::Expo { rtol, .. } = &mut s.method
            {
                *rtol = r;
            }
        }
        let names = |c: Causality| {
            self.vars
                .iter()
                .filter(|v| v.causality == c)
                .map(|v| v.name.clone())
                .collect::<Vec<_>>()
        };
        let plant = Plant::new(
            &self.asm,
            &s,
            &names(Causality::Input),
            &names(Causality::Output),
        )
        .map_err(|e| e.to_string())?;
        self.plant = Some(plant);
        self.plant_key = key;
        self.outputs_fresh = false;
        Ok(())
    }

    /// The plant of the current parameters: the one built last when they
    /// have not changed since (fmi2Reset resets it), else a new one.
    fn plant(&mut self) -> Result<&mut Plant, String> {
        let key = self.key();
        let same = key.len() == self.plant_key.len()
            && key
                .iter()
                .zip(&self.plant_key)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        if self.plant.is_none() || !same {
            self.build(key)?;
        }
        let p = self.plant.as_mut().ok_or("no plant")?;
        for i in 0..self.n_inputs {
            p.set_input(i, self.values[i]).map_err(|e| e.to_string())?;
        }
        Ok(p)
    }

    fn refresh_outputs(&mut self) -> Result<(), String> {
        if self.outputs_fresh {
            return Ok(());
        }
        let (ni, no) = (self.n_inputs, self.n_outputs);
        let out = self.plant()?.outputs().map_err(|e| e.to_string())?;
        self.values[ni..ni + no].copy_from_slice(&out);
        self.outputs_fresh = true;
        Ok(())
    }

    fn var(&self, vr: fmi2ValueReference) -> Result<&Variable, String> {
        self.vars.get(vr as usize).ok_or_else(|| {
            format!(
                "unknown value reference {vr}: this FMU has {} variables (0..{})",
                self.vars.len(),
                self.vars.len().saturating_sub(1)
            )
        })
    }

    fn get(
        &mut self,
        vrs: &[fmi2ValueReference],
        out: &mut [f64],
        integer: bool,
    ) -> Result<(), String> {
        for &vr in vrs {
            let v = self.var(vr)?;
            if v.integer != integer {
                return Err(format!(
                    "`{}` (value reference {vr}) is an {}",
                    v.name,
                    if v.integer { "Integer" } else { "Real" }
                ));
            }
        }
        if vrs
            .iter()
            .any(|&vr| self.vars[vr as usize].causality == Causality::Output)
        {
            if self.mode == Mode::Instantiated {
                return Err("outputs are available from fmi2EnterInitializationMode on".into());
            }
            self.refresh_outputs()?;
        }
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = self.values[vr as usize];
        }
        Ok(())
    }

    fn set(
        &mut self,
        vrs: &[fmi2ValueReference],
        vals: &[f64],
        integer: bool,
    ) -> Result<(), String> {
        for (&vr, &x) in vrs.iter().zip(vals) {
            let v = self.var(vr)?;
            if v.integer != integer {
                return Err(format!(
                    "`{}` (value reference {vr}) is an {}",
                    v.name,
                    if v.integer { "Integer" } else { "Real" }
                ));
            }
            match v.causality {
                Causality::Output => {
                    return Err(format!("`{}` is an output: it cannot be set", v.name))
                }
                Causality::Parameter if matches!(self.mode, Mode::Stepping | Mode::Terminated) => {
                    return Err(format!(
                        "`{}` is a fixed parameter: set it before fmi2ExitInitializationMode",
                        v.name
                    ))
                }
                _ => {}
            }
            if !x.is_finite() {
                return Err(format!(
                    "`{}` (value reference {vr}) = {x}: expected a finite number",
                    v.name
                ));
            }
        }
        for (&vr, &x) in vrs.iter().zip(vals) {
            self.values[vr as usize] = x;
        }
        self.outputs_fresh = false;
        Ok(())
    }
}

/// Run `f` on the instance `c`, logging its error or a panic.
unsafe fn with(
    c: fmi2Component,
    what: &str,
    f: impl FnOnce(&mut Instance) -> Result<(), String>,
) -> fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: `c` is an instance made by fmi2Instantiate and not yet freed.
    let inst = unsafe { &mut *(c as *mut Instance) };
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(Ok(())) => OK,
        Ok(Err(m)) => {
            inst.log(ERROR, &format!("{what}: {m}"));
            ERROR
        }
        Err(p) => {
            let m = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            inst.log(ERROR, &format!("{what}: internal error (panic): {m}"));
            ERROR
        }
    }
}

fn slice<'a, T>(p: *const T, n: usize) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err("NULL array".into());
    }
    // SAFETY: the host passes `n` elements at `p`.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

fn slice_mut<'a, T>(p: *mut T, n: usize) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err("NULL array".into());
    }
    // SAFETY: the host passes room for `n` elements at `p`.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// `fmi2GetTypesPlatform`: `"default"`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: `"2.0"`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`: accepted (errors are always logged).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    _on: fmi2Boolean,
    _n: usize,
    _cats: *const fmi2String,
) -> fmi2Status {
    unsafe { with(c, "fmi2SetDebugLogging", |_| Ok(())) }
}

/// `fmi2Instantiate`: loads resources/ (the model, once per process and
/// model); NULL with a logged message on an error.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: c_int,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    _loggingOn: fmi2Boolean,
) -> fmi2Component {
    let r = catch_unwind(AssertUnwindSafe(|| unsafe {
        instantiate(
            instanceName,
            fmuType,
            fmuGUID,
            fmuResourceLocation,
            functions,
        )
    }));
    let msg = match r {
        Ok(Ok(inst)) => return Box::into_raw(inst) as fmi2Component,
        Ok(Err(m)) => m,
        Err(_) => "internal error (panic)".to_string(),
    };
    if !functions.is_null() {
        // SAFETY: non-null pointer to the host's callback struct.
        let f = unsafe { &*functions };
        let name = if instanceName.is_null() {
            c"dasfa".to_owned()
        } else {
            // SAFETY: NUL-terminated string from the host.
            unsafe { CStr::from_ptr(instanceName) }.to_owned()
        };
        log_to(
            f.logger,
            f.componentEnvironment,
            &name,
            ERROR,
            &format!("fmi2Instantiate: {msg}"),
        );
    }
    std::ptr::null_mut()
}

/// `fmi2FreeInstance`.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if !c.is_null() {
        let _ = catch_unwind(|| {
            // SAFETY: made by fmi2Instantiate, freed once.
            drop(unsafe { Box::from_raw(c as *mut Instance) });
        });
    }
}

/// `fmi2SetupExperiment`: `tolerance` (> 0) becomes the adaptive
/// integrators' relative tolerance; the start time must be 0.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    _stopTimeDefined: fmi2Boolean,
    _stopTime: fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, "fmi2SetupExperiment", |i| {
            if i.mode != Mode::Instantiated {
                return Err("call it before fmi2EnterInitializationMode".into());
            }
            if toleranceDefined != 0 {
                if !(tolerance.is_finite() && tolerance > 0.0) {
                    return Err(format!(
                        "tolerance {tolerance}: expected a finite tolerance > 0"
                    ));
                }
                i.rtol_override = Some(tolerance);
            }
            if startTime != 0.0 {
                return Err(format!(
                    "startTime {startTime} s: the plant starts at t = 0 (its driven hinges' profiles are in absolute time)"
                ));
            }
            Ok(())
        })
    }
}

/// `fmi2EnterInitializationMode`.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        with(c, "fmi2EnterInitializationMode", |i| {
            if i.mode != Mode::Instantiated {
                return Err("the instance is already initialized (fmi2Reset first)".into());
            }
            i.mode = Mode::Initialization;
            Ok(())
        })
    }
}

/// `fmi2ExitInitializationMode`: builds the plant from the parameters.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        with(c, "fmi2ExitInitializationMode", |i| {
            if i.mode != Mode::Initialization {
                return Err("call fmi2EnterInitializationMode first".into());
            }
            i.plant()?;
            i.mode = Mode::Stepping;
            Ok(())
        })
    }
}

/// `fmi2Terminate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    unsafe {
        with(c, "fmi2Terminate", |i| {
            i.mode = Mode::Terminated;
            Ok(())
        })
    }
}

/// `fmi2Reset`: back to the state after fmi2Instantiate (start values).
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    unsafe {
        with(c, "fmi2Reset", |i| {
            i.mode = Mode::Instantiated;
            i.values.clone_from(&i.starts);
            i.rtol_override = None;
            if let Some(p) = i.plant.as_mut() {
                p.reset();
            }
            i.outputs_fresh = false;
            Ok(())
        })
    }
}

/// `fmi2GetReal`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, "fmi2GetReal", |i| {
            let vrs = slice(vr, nvr)?;
            let out = slice_mut(value, nvr)?;
            i.get(vrs, out, false)
        })
    }
}

/// `fmi2GetInteger`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        with(c, "fmi2GetInteger", |i| {
            let vrs = slice(vr, nvr)?;
            let out = slice_mut(value, nvr)?;
            let mut tmp = vec![0.0; nvr];
            i.get(vrs, &mut tmp, true)?;
            for (o, x) in out.iter_mut().zip(tmp) {
                *o = x as fmi2Integer;
            }
            Ok(())
        })
    }
}

/// `fmi2SetReal`: inputs (held from the next step on) and parameters
/// (before fmi2ExitInitializationMode); NaN and infinities are errors.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, "fmi2SetReal", |i| {
            let vrs = slice(vr, nvr)?;
            let vals = slice(value, nvr)?;
            i.set(vrs, vals, false)
        })
    }
}

/// `fmi2SetInteger`: the integer parameters (`integrator.method`, `equations`).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    unsafe {
        with(c, "fmi2SetInteger", |i| {
            let vrs = slice(vr, nvr)?;
            let vals: Vec<f64> = slice(value, nvr)?.iter().map(|&x| x as f64).collect();
            i.set(vrs, &vals, true)
        })
    }
}

/// `fmi2DoStep`: integrate from `currentCommunicationPoint` over
/// `communicationStepSize` with the inputs held.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with(c, "fmi2DoStep", |i| {
            if i.mode != Mode::Stepping {
                return Err("call fmi2ExitInitializationMode before the first step".into());
            }
            let p = i.plant()?;
            p.do_step(currentCommunicationPoint, communicationStepSize)
                .map_err(|e| e.to_string())?;
            i.outputs_fresh = false;
            Ok(())
        })
    }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` (2) is the plant's time.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, "fmi2GetRealStatus", |i| {
            if s != 2 || value.is_null() {
                return Err(format!(
                    "status kind {s}: only fmi2LastSuccessfulTime (2) is provided"
                ));
            }
            *value = i.plant.as_ref().map_or(0.0, |p| p.time());
            Ok(())
        })
    }
}

macro_rules! unsupported {
    ($name:ident, $why:expr, $($arg:ident : $ty:ty),*) => {
        #[doc = concat!("`", stringify!($name), "`: not supported (fmi2Error, logged).")]
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: fmi2Component, $($arg: $ty),*) -> fmi2Status {
            $(let _ = $arg;)*
            unsafe { with(c, stringify!($name), |_| Err($why.to_string())) }
        }
    };
}

const NO_STATE: &str = "this FMU cannot get or set its state (canGetAndSetFMUstate=\"false\")";
unsupported!(fmi2GetBoolean, "the FMU has no Boolean variables", vr: *const fmi2ValueReference, n: usize, v: *mut fmi2Boolean);
unsupported!(fmi2SetBoolean, "the FMU has no Boolean variables", vr: *const fmi2ValueReference, n: usize, v: *const fmi2Boolean);
unsupported!(fmi2GetString, "the FMU has no String variables", vr: *const fmi2ValueReference, n: usize, v: *mut fmi2String);
unsupported!(fmi2SetString, "the FMU has no String variables", vr: *const fmi2ValueReference, n: usize, v: *const fmi2String);
unsupported!(fmi2GetFMUstate, NO_STATE, s: *mut *mut c_void);
unsupported!(fmi2SetFMUstate, NO_STATE, s: *mut c_void);
unsupported!(fmi2FreeFMUstate, NO_STATE, s: *mut *mut c_void);
unsupported!(fmi2SerializedFMUstateSize, NO_STATE, s: *mut c_void, size: *mut usize);
unsupported!(fmi2SerializeFMUstate, NO_STATE, s: *mut c_void, b: *mut c_char, size: usize);
unsupported!(fmi2DeSerializeFMUstate, NO_STATE, b: *const c_char, size: usize, s: *mut *mut c_void);
unsupported!(fmi2GetDirectionalDerivative, "no directional derivatives (providesDirectionalDerivative=\"false\")",
    u: *const fmi2ValueReference, nu: usize, k: *const fmi2ValueReference, nk: usize, dk: *const fmi2Real, du: *mut fmi2Real);
unsupported!(fmi2SetRealInputDerivatives, "inputs are held constant over a step (no input derivatives)",
    vr: *const fmi2ValueReference, n: usize, order: *const fmi2Integer, v: *const fmi2Real);
unsupported!(fmi2GetRealOutputDerivatives, "no output derivatives",
    vr: *const fmi2ValueReference, n: usize, order: *const fmi2Integer, v: *mut fmi2Real);
unsupported!(
    fmi2CancelStep,
    "steps are synchronous: there is no step to cancel",
);
unsupported!(fmi2GetStatus, "steps are synchronous: no asynchronous status", s: c_int, v: *mut fmi2Status);
unsupported!(fmi2GetIntegerStatus, "no integer status", s: c_int, v: *mut fmi2Integer);
unsupported!(fmi2GetBooleanStatus, "no boolean status", s: c_int, v: *mut fmi2Boolean);
unsupported!(fmi2GetStringStatus, "no string status", s: c_int, v: *mut fmi2String);
