//! The sweep description ([`SweepSpec`]): plain serde types read the same way
//! from a `[sweep]` table of model.toml, from a TOML file of its own
//! (`dasfa sweep model.toml --spec sweep.toml`, the keys at its top level or
//! under `[sweep]`) and from a Python dict. Unknown keys are rejected; every
//! error names the key path (`sweep.perturb[1].normal.std`), which the TOML
//! front places at its file and line. The reference of every key is
//! `docs/sweep.md`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::error::{Error, Result};
use crate::model::{spec_from, SpecOrigin, TomlSpans};
use crate::sim::MetricsSpec;
use crate::workflow::parse_degrees;

/// Where a sweep description comes from ([`SweepSpec::resolve`]).
#[derive(Debug, Clone, PartialEq)]
pub enum SweepInput {
    /// The model's `[sweep]` table (or the default sweep without one).
    Model,
    /// A sweep file (`--spec`), read when resolved.
    File(PathBuf),
    /// A sweep file's text, read already (`path` for messages and for the
    /// files it names).
    Text {
        /// The file's text.
        text: String,
        /// Where it came from.
        path: PathBuf,
    },
    /// A table built in memory (a Python dict), the keys of `[sweep]`.
    Table(toml::Table),
}

/// The options that replace a sweep's keys (`dasfa sweep --angle / --scenario
/// / --cases / --seed / --chunk`, the keyword arguments of `dasfa.sweep`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SweepOverrides {
    /// `(appendage, grid text)`: degrees, `"0:360:5"`, `"0,90"` or `"30"`.
    pub angles: Vec<(String, String)>,
    /// The closed-loop scenario file (relative to the working directory);
    /// adds the `closed_loop` output.
    pub scenario: Option<PathBuf>,
    /// Draws per grid point `N_d`.
    pub cases: Option<u64>,
    /// Seed of the draws `S`.
    pub seed: Option<u64>,
    /// Cases per chunk.
    pub chunk: Option<u64>,
}

/// The whole sweep: hinge-angle grids, Monte Carlo draws of the
/// perturbations, what to compute per case, how to chunk the output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// `angles = { NAME = "0:360:5" | [0, 90, 180] }`: the grid of each
    /// named appendage, degrees. The full grid is their tensor product, the
    /// appendages in model order (the first one named in the model varies
    /// slowest); appendages not named stay at the model's `angle_deg`.
    #[serde(default)]
    pub angles: BTreeMap<String, AngleValues>,
    /// `cases`: Monte Carlo draws per grid point `N_d` (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cases: Option<u64>,
    /// `seed`: the seed `S` of every draw (default 0).
    #[serde(default)]
    pub seed: u64,
    /// `[[sweep.perturb]]`: the perturbed parameters, in draw order.
    #[serde(default)]
    pub perturb: Vec<PerturbSpec>,
    /// `outputs`: what each case computes (default `["modes"]`).
    #[serde(default = "default_outputs")]
    pub outputs: Vec<OutputKind>,
    /// `n_frequencies`: the first `K` elastic system frequencies written as
    /// the scalar columns `f1_hz .. fK_hz` (default 10).
    #[serde(default = "default_k")]
    pub n_frequencies: usize,
    /// `chunk`: cases per output chunk (default 64).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chunk: Option<u64>,
    /// `linear = { inputs = [...], outputs = [...], translation = "..." }`:
    /// the channels of the `linear` output (each key absent: the model's
    /// `[linear]`, then the default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear: Option<toml::Table>,
    /// `reduction = { method, order | tolerance, ... }`: the reduction of
    /// the `reduced` output, the keys of model.toml's `[reduction]`
    /// (docs/reduction.md; absent: the model's `[reduction]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reduction: Option<toml::Table>,
    /// `scenario = "slew.toml"`: the scenario file of the `closed_loop`
    /// output (relative to the file the sweep came from; to the working
    /// directory for a spec built in memory). Each case runs it on its
    /// perturbed model, its hinges starting at the case's grid angles where
    /// the scenario's `[initial]` does not set them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<PathBuf>,
    /// `metrics = { settle_band_deg, error_at_s, peak_nodes }`: the
    /// closed-loop metrics of the `closed_loop` output ([`MetricsSpec`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metrics: Option<MetricsSpec>,
    /// `arrays = ["frequencies_hz", ...]`: the arrays written to the
    /// arrays table (default: every array the outputs give; `[]`: none,
    /// the scalars only). The names: `frequencies_hz`, `participation`
    /// (modes), `linear.A` .. `linear.D`, `reduced.A` .. `reduced.D`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arrays: Option<Vec<String>>,
    /// `logs = true`: also write each case's simulation log,
    /// `DIR/logs/case-NNNNNNNN.mcap` (default false: the metrics are
    /// accumulated from the samples, no log is written).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub logs: bool,
}

impl Default for SweepSpec {
    /// No grid, one draw, no perturbation, `outputs = ["modes"]`, `K = 10`.
    fn default() -> Self {
        SweepSpec {
            angles: BTreeMap::new(),
            cases: None,
            seed: 0,
            perturb: Vec::new(),
            outputs: default_outputs(),
            n_frequencies: default_k(),
            chunk: None,
            linear: None,
            reduction: None,
            scenario: None,
            metrics: None,
            arrays: None,
            logs: false,
        }
    }
}

fn default_outputs() -> Vec<OutputKind> {
    vec![OutputKind::Modes]
}

fn default_k() -> usize {
    10
}

/// What a case computes (`outputs = [...]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputKind {
    /// System frequencies and the kinetic-energy share of each component per mode.
    Modes,
    /// The linear model `A, B, C, D` on the `linear` channels.
    Linear,
    /// The reduced model of the model's `[reduction]` table.
    Reduced,
    /// The closed-loop metrics of `scenario` (settling time, attitude error,
    /// peak torques and node outputs: [`crate::sim::metrics`]).
    ClosedLoop,
}

impl OutputKind {
    /// The spelling in `outputs`.
    pub fn name(self) -> &'static str {
        match self {
            OutputKind::Modes => "modes",
            OutputKind::Linear => "linear",
            OutputKind::Reduced => "reduced",
            OutputKind::ClosedLoop => "closed_loop",
        }
    }
}

/// One appendage's grid: a string for [`parse_degrees`] (`"0:360:5"`,
/// `"0,90"`, `"30"`) or an array of numbers, degrees.
#[derive(Debug, Clone, PartialEq)]
pub enum AngleValues {
    /// The string as written.
    Text(String),
    /// The degrees as written.
    List(Vec<f64>),
}

impl AngleValues {
    /// The degrees of the grid (errors say what was expected).
    pub fn degrees(&self) -> std::result::Result<Vec<f64>, String> {
        match self {
            AngleValues::Text(s) => parse_degrees(s),
            AngleValues::List(v) => {
                if v.is_empty() {
                    return Err("expected at least one angle".into());
                }
                if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                    return Err(format!("{x} is not a finite number of degrees"));
                }
                Ok(v.clone())
            }
        }
    }
}

impl Serialize for AngleValues {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            AngleValues::Text(t) => s.serialize_str(t),
            AngleValues::List(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for AngleValues {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = AngleValues;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "degrees: a string \"0:360:5\" / \"0,90\" / \"30\" or an array of numbers",
                )
            }
            fn visit_str<E: de::Error>(self, s: &str) -> std::result::Result<AngleValues, E> {
                Ok(AngleValues::Text(s.to_string()))
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> std::result::Result<AngleValues, E> {
                Ok(AngleValues::List(vec![x]))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> std::result::Result<AngleValues, E> {
                Ok(AngleValues::List(vec![x as f64]))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> std::result::Result<AngleValues, E> {
                Ok(AngleValues::List(vec![x as f64]))
            }
            fn visit_seq<A: SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> std::result::Result<AngleValues, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = a.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(AngleValues::List(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// What a perturbation changes (`target`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// The natural frequencies `Omega` of `component` (all its modes, or
    /// `mode`): a scale factor (stiffness `Omega^2` scales by its square;
    /// the damping ratios stay).
    Frequency,
    /// The damping ratios `zeta` of `component` (all modes or `mode`): a scale factor.
    Damping,
    /// The core's mass, kg: a scale factor or an offset (`apply = "add"`).
    CoreMass,
    /// The core's centre of mass along `axis` (`x`, `y`, `z`, in B), m: an offset.
    CoreCenterOfMass,
    /// The core's inertia about its centre of mass, kg m^2: all of it
    /// scaled, or one entry `axis` (`xx`, `yy`, `zz`, `xy`, `xz`, `yz`;
    /// an off-diagonal entry and its mirror together) scaled or offset.
    CoreInertia,
    /// The hinge spring of appendage `component`, N m/rad: scale or offset.
    HingeStiffness,
    /// The hinge damper of appendage `component`, N m s/rad: scale or offset.
    HingeDamping,
}

impl Target {
    /// The spelling in `target`.
    pub fn name(self) -> &'static str {
        match self {
            Target::Frequency => "frequency",
            Target::Damping => "damping",
            Target::CoreMass => "core_mass",
            Target::CoreCenterOfMass => "core_center_of_mass",
            Target::CoreInertia => "core_inertia",
            Target::HingeStiffness => "hinge_stiffness",
            Target::HingeDamping => "hinge_damping",
        }
    }
}

/// How a drawn value `x` changes its parameter `p` (`apply`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Apply {
    /// `p * x`.
    Scale,
    /// `p + x`, in SI units (kg, m, kg m^2, N m/rad, N m s/rad).
    Add,
}

/// `uniform = { low, high }`: uniform on `[low, high)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UniformSpec {
    /// Lower bound.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
}

/// `normal = { mean, std }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NormalSpec {
    /// Mean `mu`.
    pub mean: f64,
    /// Standard deviation `sigma` (> 0).
    pub std: f64,
}

/// `lognormal = { median, factor }`: `x = median * factor^z`, `z` standard
/// normal; i.e. `ln x` is normal with mean `ln(median)` and standard
/// deviation `ln(factor)` (`factor` the 1-sigma multiplicative factor:
/// 68 % of the draws lie in `[median / factor, median * factor]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LognormalSpec {
    /// The median (> 0).
    pub median: f64,
    /// The 1-sigma multiplicative factor (> 1).
    pub factor: f64,
}

/// `truncated_normal = { mean, std, low, high }`: the normal `N(mean, std^2)`
/// conditioned on `[low, high]` (drawn by rejection).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruncatedNormalSpec {
    /// Mean of the untruncated normal.
    pub mean: f64,
    /// Standard deviation of the untruncated normal (> 0).
    pub std: f64,
    /// Lower bound.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
}

/// `[[sweep.perturb]]`: one perturbed parameter and its distribution
/// (exactly one of `uniform`, `normal`, `lognormal`, `truncated_normal`,
/// `values`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerturbSpec {
    /// What it changes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<Target>,
    /// The component (`frequency`, `damping`: the body or an appendage)
    /// or the appendage (`hinge_*`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub component: Option<String>,
    /// One mode of `component`, by its id in the modal file (default: all its modes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<u32>,
    /// `core_center_of_mass`: `x`, `y`, `z`; `core_inertia`: `xx` ... `yz`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<String>,
    /// `scale` (default) or `add`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub apply: Option<Apply>,
    /// The column name (default from the target: `frequency.array_py`,
    /// `frequency.array_py.mode3`, `core_inertia.xy`, ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Uniform distribution.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uniform: Option<UniformSpec>,
    /// Normal distribution.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<NormalSpec>,
    /// Log-normal distribution.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lognormal: Option<LognormalSpec>,
    /// Truncated normal distribution.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truncated_normal: Option<TruncatedNormalSpec>,
    /// Explicit values: draw `d` takes `values[d mod len]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<f64>>,
}

/// A checked distribution.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on `[low, high)`.
    Uniform(UniformSpec),
    /// Normal.
    Normal(NormalSpec),
    /// Log-normal (median, factor).
    Lognormal(LognormalSpec),
    /// Truncated normal.
    TruncatedNormal(TruncatedNormalSpec),
    /// Explicit values, cycled by draw index.
    Values(Vec<f64>),
}

impl PerturbSpec {
    /// The one distribution given, checked; errors name `key` (`sweep.perturb[2]`).
    pub fn distribution(&self, key: &str) -> Result<Distribution> {
        let mut given = Vec::new();
        if let Some(u) = self.uniform {
            given.push(("uniform", Distribution::Uniform(u)));
        }
        if let Some(n) = self.normal {
            given.push(("normal", Distribution::Normal(n)));
        }
        if let Some(l) = self.lognormal {
            given.push(("lognormal", Distribution::Lognormal(l)));
        }
        if let Some(t) = self.truncated_normal {
            given.push(("truncated_normal", Distribution::TruncatedNormal(t)));
        }
        if let Some(v) = &self.values {
            given.push(("values", Distribution::Values(v.clone())));
        }
        if given.len() != 1 {
            return Err(Error::spec(
                key,
                format!(
                    "give exactly one distribution: uniform = {{ low, high }}, normal = {{ mean, std }}, lognormal = {{ median, factor }}, truncated_normal = {{ mean, std, low, high }} or values = [...]{}",
                    if given.is_empty() {
                        String::new()
                    } else {
                        format!(
                            " (found {})",
                            given.iter().map(|g| g.0).collect::<Vec<_>>().join(", ")
                        )
                    }
                ),
            ));
        }
        let (name, d) = given.pop().expect("one");
        let k = format!("{key}.{name}");
        let finite = |xs: &[f64]| xs.iter().all(|x| x.is_finite());
        match &d {
            Distribution::Uniform(u) => {
                if !(finite(&[u.low, u.high]) && u.low < u.high) {
                    return Err(Error::spec(
                        k,
                        format!(
                            "low = {}, high = {}: expected finite low < high",
                            u.low, u.high
                        ),
                    ));
                }
            }
            Distribution::Normal(n) => {
                if !(finite(&[n.mean, n.std]) && n.std > 0.0) {
                    return Err(Error::spec(
                        k,
                        format!(
                            "mean = {}, std = {}: expected a finite mean and std > 0",
                            n.mean, n.std
                        ),
                    ));
                }
            }
            Distribution::Lognormal(l) => {
                if !(finite(&[l.median, l.factor]) && l.median > 0.0 && l.factor > 1.0) {
                    return Err(Error::spec(
                        k,
                        format!(
                            "median = {}, factor = {}: expected median > 0 and a 1-sigma factor > 1",
                            l.median, l.factor
                        ),
                    ));
                }
            }
            Distribution::TruncatedNormal(t) => {
                if !(finite(&[t.mean, t.std, t.low, t.high]) && t.std > 0.0 && t.low < t.high) {
                    return Err(Error::spec(
                        k,
                        format!(
                            "mean = {}, std = {}, low = {}, high = {}: expected std > 0 and low < high",
                            t.mean, t.std, t.low, t.high
                        ),
                    ));
                }
                // the rejection sampler needs the interval to hold some of the mass
                let z = |x: f64| (x - t.mean) / t.std;
                if z(t.low) > 5.0 || z(t.high) < -5.0 {
                    return Err(Error::spec(
                        k,
                        "[low, high] lies more than 5 std from the mean: give a distribution that holds it",
                    ));
                }
            }
            Distribution::Values(v) => {
                if v.is_empty() || !finite(v) {
                    return Err(Error::spec(k, "expected at least one finite value"));
                }
            }
        }
        Ok(d)
    }
}

/// Where a sweep spec came from, to place its key errors: a `[sweep]`
/// table of model.toml (keys `sweep.KEY`), a sweep file with its keys at
/// the top level (keys `KEY`) or under `[sweep]`, or memory.
#[derive(Debug, Clone, Default)]
pub struct SweepSource {
    /// The file (or memory).
    pub origin: SpecOrigin,
    /// The file has the keys at its top level, not under `[sweep]`.
    pub top_level: bool,
}

impl SweepSource {
    /// A spec built in code or from a Python dict (key paths `sweep.KEY`).
    pub fn memory() -> SweepSource {
        SweepSource::default()
    }

    /// A `[sweep]` table of the file (or memory) `origin`.
    pub fn table_in(origin: &SpecOrigin) -> SweepSource {
        SweepSource {
            origin: origin.clone(),
            top_level: false,
        }
    }

    /// `path` (a file the sweep names, e.g. `scenario`) as seen from here:
    /// relative to the sweep's file, else to the working directory.
    pub fn resolve(&self, path: &Path) -> PathBuf {
        match self.origin.path().and_then(Path::parent) {
            Some(dir) if path.is_relative() => dir.join(path),
            _ => path.to_path_buf(),
        }
    }

    /// `e` with its key as the file writes it (`sweep.` dropped for a
    /// top-level file), located at its line when the spec came from a file.
    pub fn locate(&self, e: Error) -> Error {
        match e {
            Error::Spec { key, message } if self.top_level => {
                let k = match key.strip_prefix("sweep.") {
                    Some(k) => k.to_string(),
                    None if key == "sweep" => String::new(),
                    None => key,
                };
                self.origin.locate(Error::Spec { key: k, message })
            }
            e => self.origin.locate(e),
        }
    }
}

impl SweepSpec {
    /// A spec from the keys of a `[sweep]` table (TOML or a Python dict
    /// converted to TOML values); key errors are `sweep.KEY` paths placed
    /// by `source` (file and line).
    pub fn from_table(table: &toml::Table, source: &SweepSource) -> Result<SweepSpec> {
        let mut wrapped = toml::Table::new();
        wrapped.insert("sweep".into(), toml::Value::Table(table.clone()));
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Wrapper {
            sweep: SweepSpec,
        }
        let w: Wrapper = spec_from(toml::Value::Table(wrapped)).map_err(|e| source.locate(e))?;
        Ok(w.sweep)
    }

    /// The sweep of `input` on `study` with `overrides` applied: the one
    /// rule of `dasfa sweep` and Python's `dasfa.sweep`. A file (read once)
    /// or an in-memory table, else the model's `[sweep]` table, else the
    /// default (one case at the model's angles); then each override
    /// replaces its key (an angle grid replaces that appendage's grid, a
    /// scenario adds the `closed_loop` output). A relative `scenario` is
    /// made absolute here (against the sweep's file, or the working
    /// directory), so the spec can travel without its file.
    pub fn resolve(
        study: &crate::workflow::Study,
        input: &SweepInput,
        overrides: &SweepOverrides,
    ) -> Result<(SweepSpec, SweepSource)> {
        let (mut spec, source) = match input {
            SweepInput::File(p) => SweepSpec::load(p)?,
            SweepInput::Text { text, path } => SweepSpec::parse(text, path)?,
            SweepInput::Table(t) => (
                SweepSpec::from_table(t, &SweepSource::memory())?,
                SweepSource::memory(),
            ),
            SweepInput::Model => match study.sweep_table() {
                Some(t) => {
                    let src = SweepSource::table_in(study.origin());
                    (SweepSpec::from_table(t, &src)?, src)
                }
                None => (SweepSpec::default(), SweepSource::memory()),
            },
        };
        for (name, text) in &overrides.angles {
            spec.angles
                .insert(name.clone(), AngleValues::Text(text.clone()));
        }
        if let Some(p) = &overrides.scenario {
            spec.scenario = Some(p.clone());
            if !spec.outputs.contains(&OutputKind::ClosedLoop) {
                spec.outputs.push(OutputKind::ClosedLoop);
            }
        }
        if let Some(p) = &spec.scenario {
            let p = if overrides.scenario.is_some() {
                p.clone()
            } else {
                source.resolve(p)
            };
            spec.scenario = Some(std::path::absolute(&p).map_err(|e| Error::io(&p, e))?);
        }
        if let Some(n) = overrides.cases {
            spec.cases = Some(n);
        }
        if let Some(s) = overrides.seed {
            spec.seed = s;
        }
        if let Some(c) = overrides.chunk {
            spec.chunk = Some(c);
        }
        Ok((spec, source))
    }

    /// Read a sweep file: its keys at the top level or under `[sweep]`;
    /// errors name the file, line and key.
    pub fn load(path: &Path) -> Result<(SweepSpec, SweepSource)> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        SweepSpec::parse(&text, path)
    }

    /// Parse sweep-file `text` (from `path`, for messages).
    pub fn parse(text: &str, path: &Path) -> Result<(SweepSpec, SweepSource)> {
        let (spans, table) = TomlSpans::parse(path, text)?;
        let origin = SpecOrigin::Toml(Arc::new(spans));
        let (table, top_level) = match (table.get("sweep"), table.len()) {
            (Some(toml::Value::Table(t)), 1) => (t.clone(), false),
            _ => (table, true),
        };
        let source = SweepSource { origin, top_level };
        let spec = SweepSpec::from_table(&table, &source)?;
        Ok((spec, source))
    }

    /// The Monte Carlo draws per grid point `N_d`.
    pub fn n_draws(&self) -> u64 {
        self.cases.unwrap_or(1)
    }
}
