//! Sweeps over hinge angles and Monte Carlo perturbations (docs/sweep.md).
//!
//! A [`Plan`] is built once from a [`Study`] and a [`SweepSpec`]; it numbers
//! the cases `k = 0 .. n_cases`:
//!
//! - the angle grid has `N_g` points (the tensor product of the named
//!   appendages' grids, [`Study::angle_grid`]), the draws `N_d` (`cases`);
//! - case `k` is grid point `g = k / N_d` with draw `d = k % N_d`, so the
//!   grid varies slowest and every grid point sees the same `N_d`
//!   perturbations (common random numbers: differences between angles are
//!   not blurred by different draws);
//! - the value of perturbation `p` in draw `d` depends only on `(seed, d, p)`
//!   ([`draw`]), so any subset of cases reproduces on any machine, in any
//!   chunking and any order.
//!
//! Each case copies the base [`Assembler`] (component invariants shared, not
//! recomputed), applies its perturbations ([`perturb`]) and computes what
//! `outputs` asks: system modes and their kinetic-energy shares per
//! component, the linear model, the reduced model. A failing case records
//! its error in its row and the sweep goes on.
//!
//! Output (`DIR/`): `sweep.json` (the spec, counts, chunk size, model hash,
//! dasfa version, column names), and per chunk of `chunk` consecutive cases
//! `cases/part-NNNNN.parquet` (one row per case: parameters, status, scalar
//! results) and `arrays/part-NNNNN.parquet` (one row per case and array:
//! `case, name, rows, cols, values`), each written to a temporary file and
//! renamed. [`Plan::run_chunk`] writes one chunk and depends on nothing
//! else (what a Dask worker calls); [`Plan::run`] runs every chunk not yet
//! complete on local threads.
#![allow(non_snake_case)]

pub mod draw;
pub mod perturb;
pub mod spec;

pub use perturb::{Component, Param, Resolved};
pub use spec::{
    AngleValues, Apply, Distribution, LognormalSpec, NormalSpec, OutputKind, PerturbSpec,
    SweepInput, SweepOverrides, SweepSource, SweepSpec, Target, TruncatedNormalSpec, UniformSpec,
};

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use nalgebra::DMatrix;

use crate::assembly::{Assembler, SystemModel, SystemModes};
use crate::error::{Error, Result};
use crate::io::parquet::{read_table, row_count, write_table, Column};
use crate::linear::{apply_channel_key, LinearOptions};
use crate::model::SpecOrigin;
use crate::reduction::{parse_spec, ReductionSpec};
use crate::sim::{load_scenario, McapSink, MetricsSink, MetricsSpec, Sample, Scenario, Sink};
use crate::workflow::{AngleGrid, Study};

/// Cases per chunk when the spec does not say.
pub const DEFAULT_CHUNK: u64 = 64;

/// One case's inputs: where it sits in the grid and its drawn values.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// The case index `k`.
    pub case: u64,
    /// The grid point `g = k / N_d`.
    pub grid_point: u64,
    /// The draw `d = k % N_d`.
    pub draw: u64,
    /// Index in each named grid (model order of the appendages).
    pub grid_index: Vec<usize>,
    /// Every appendage's hinge angle `theta`, rad.
    pub angles: Vec<f64>,
    /// Each perturbation's value (the draw's error message if it failed).
    pub values: Vec<std::result::Result<f64, String>>,
}

/// One named array of a case, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// Its name (`frequencies_hz`, `participation`, `linear.A`, ...).
    pub name: String,
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// `rows * cols` values, row by row.
    pub values: Vec<f64>,
}

impl Array {
    fn from_matrix(name: &str, m: &DMatrix<f64>) -> Array {
        // row-major from nalgebra's column-major storage, reading it in order
        let (r, c) = m.shape();
        let mut values = vec![0.0; r * c];
        for (j, col) in m.as_slice().chunks_exact(r.max(1)).enumerate() {
            for (i, x) in col.iter().enumerate() {
                values[i * c + j] = *x;
            }
        }
        Array {
            name: name.to_string(),
            rows: m.nrows(),
            cols: m.ncols(),
            values,
        }
    }
}

/// What one case gave.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    /// Its inputs.
    pub case: Case,
    /// `Ok` or the error message (the case's scalars are then NaN and it has no arrays).
    pub status: std::result::Result<(), String>,
    /// The scalar results, in the order of [`Plan::scalar_names`] (NaN where undefined).
    pub scalars: Vec<f64>,
    /// The array results.
    pub arrays: Vec<Array>,
}

/// A chunk's progress, reported by [`Plan::run`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkDone {
    /// The chunk index.
    pub chunk: usize,
    /// Its cases.
    pub cases: u64,
    /// Of them, those that failed.
    pub failed: u64,
    /// True when it was complete on disk already and not recomputed.
    pub skipped: bool,
}

/// What [`Plan::run`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunSummary {
    /// Cases in the sweep (in the shard, for [`Plan::run_shard`]).
    pub cases: u64,
    /// Cases that failed (their rows hold the message).
    pub failed: u64,
    /// Chunks computed in this run.
    pub chunks_run: usize,
    /// Chunks found complete and skipped.
    pub chunks_skipped: usize,
    /// Cases computed in this run.
    pub cases_run: u64,
}

/// The `closed_loop` output: the scenario every case runs and its metrics.
#[derive(Debug, Clone)]
struct ClosedLoop {
    scenario: Scenario,
    metrics: MetricsSpec,
}

/// A sweep ready to run (module doc).
#[derive(Debug, Clone)]
pub struct Plan {
    study: Study,
    spec: SweepSpec,
    /// Appendage index of each named grid, model order.
    grid_appendages: Vec<usize>,
    /// Length of each named grid.
    grid_sizes: Vec<usize>,
    /// The angle sets, rad, one per grid point.
    grid: Vec<Vec<f64>>,
    params: Vec<Param>,
    linear: Option<LinearOptions>,
    reduction: Option<(ReductionSpec, LinearOptions)>,
    closed_loop: Option<ClosedLoop>,
    chunk: u64,
    model_hash: String,
}

impl Plan {
    /// Check `spec` against `study` (`source` places key errors: the file
    /// the spec came from, or memory) and number the cases.
    pub fn new(study: &Study, spec: SweepSpec, source: &SweepSource) -> Result<Plan> {
        let loc = |e: Error| source.locate(e);
        let sc = study.spacecraft();
        for name in spec.angles.keys() {
            if sc.appendage_index(name).is_none() {
                return Err(loc(Error::spec(
                    format!("sweep.angles.{name}"),
                    format!(
                        "no appendage named `{name}`; the model has {:?}",
                        sc.appendages.iter().map(|a| &a.name).collect::<Vec<_>>()
                    ),
                )));
            }
        }
        let mut grids = Vec::new();
        let mut grid_appendages = Vec::new();
        for (i, a) in sc.appendages.iter().enumerate() {
            if let Some(v) = spec.angles.get(&a.name) {
                let deg = v
                    .degrees()
                    .map_err(|m| loc(Error::spec(format!("sweep.angles.{}", a.name), m)))?;
                grids.push(AngleGrid {
                    name: a.name.clone(),
                    angles: deg.iter().map(|d| d.to_radians()).collect(),
                });
                grid_appendages.push(i);
            }
        }
        let grid_sizes = grids.iter().map(|g| g.angles.len()).collect();
        let grid = study.angle_grid(&grids)?;
        if spec.cases == Some(0) {
            return Err(loc(Error::spec(
                "sweep.cases",
                "is 0: expected at least one case",
            )));
        }
        if spec.chunk == Some(0) {
            return Err(loc(Error::spec(
                "sweep.chunk",
                "is 0: expected at least one case per chunk",
            )));
        }
        let mut params: Vec<Param> = Vec::new();
        for (i, p) in spec.perturb.iter().enumerate() {
            let key = format!("sweep.perturb[{i}]");
            let r = Param::resolve(p, &key, sc).map_err(loc)?;
            if params.iter().any(|q| q.name == r.name) {
                return Err(loc(Error::spec(
                    key,
                    format!(
                        "a second parameter named `{}`: give `name` to tell them apart",
                        r.name
                    ),
                )));
            }
            params.push(r);
        }
        let wants = |o: OutputKind| spec.outputs.contains(&o);
        let linear = if wants(OutputKind::Linear) {
            let mut opts = study.linear_config()?.options;
            if let Some(t) = &spec.linear {
                for (k, v) in t {
                    let known = apply_channel_key(&mut opts, k, v, &|key, msg| {
                        loc(Error::spec(format!("sweep.linear.{key}"), msg))
                    })?;
                    if !known {
                        return Err(loc(Error::spec(
                            format!("sweep.linear.{k}"),
                            "unknown key; expected inputs, outputs, translation",
                        )));
                    }
                }
            }
            Some(opts)
        } else {
            None
        };
        let reduction = if wants(OutputKind::Reduced) {
            Some(match &spec.reduction {
                Some(t) => {
                    let rs = parse_spec(t, &SpecOrigin::Memory).map_err(|e| match e {
                        Error::Spec { key, message } => {
                            loc(Error::spec(format!("sweep.{key}"), message))
                        }
                        e => e,
                    })?;
                    let mut opts = study.linear_config()?.options;
                    for (k, v) in t {
                        apply_channel_key(&mut opts, k, v, &|key, msg| {
                            loc(Error::spec(format!("sweep.reduction.{key}"), msg))
                        })?;
                    }
                    (rs, opts)
                }
                None => {
                    if study.reduction_table().is_none() {
                        let i = spec
                            .outputs
                            .iter()
                            .position(|o| *o == OutputKind::Reduced)
                            .unwrap_or(0);
                        return Err(loc(Error::spec(
                            format!("sweep.outputs[{i}]"),
                            "\"reduced\" needs `reduction = { method, order }` here or the model's [reduction] table",
                        )));
                    }
                    (
                        study.reduction_spec(&Default::default())?,
                        study.reduction_channels()?,
                    )
                }
            })
        } else {
            if spec.reduction.is_some() {
                return Err(loc(Error::spec(
                    "sweep.reduction",
                    "is used by the \"reduced\" output only: add it to `outputs`",
                )));
            }
            None
        };
        let closed_loop = if wants(OutputKind::ClosedLoop) {
            Some(closed_loop(study, &spec, source, &grid)?)
        } else {
            for (k, given) in [
                ("scenario", spec.scenario.is_some()),
                ("metrics", spec.metrics.is_some()),
                ("logs", spec.logs),
            ] {
                if given {
                    return Err(loc(Error::spec(
                        format!("sweep.{k}"),
                        "is used by the \"closed_loop\" output only: add it to `outputs`",
                    )));
                }
            }
            None
        };
        if let Some(names) = &spec.arrays {
            let mut known: Vec<&str> = Vec::new();
            if wants(OutputKind::Modes) {
                known.extend(["frequencies_hz", "participation"]);
            }
            if wants(OutputKind::Linear) {
                known.extend(["linear.A", "linear.B", "linear.C", "linear.D"]);
            }
            if wants(OutputKind::Reduced) {
                known.extend(["reduced.A", "reduced.B", "reduced.C", "reduced.D"]);
            }
            for (i, n) in names.iter().enumerate() {
                if !known.contains(&n.as_str()) {
                    return Err(loc(Error::spec(
                        format!("sweep.arrays[{i}]"),
                        format!("`{n}`: the outputs give the arrays {known:?}"),
                    )));
                }
            }
        }
        let chunk = spec.chunk.unwrap_or(DEFAULT_CHUNK);
        let model_hash = model_hash(study, closed_loop.as_ref().map(|c| &c.scenario));
        Ok(Plan {
            study: study.clone(),
            spec,
            grid_appendages,
            grid_sizes,
            grid,
            params,
            linear,
            reduction,
            closed_loop,
            chunk,
            model_hash,
        })
    }

    /// The spec.
    pub fn spec(&self) -> &SweepSpec {
        &self.spec
    }

    /// Cases in the sweep: grid points times draws.
    pub fn n_cases(&self) -> u64 {
        self.grid.len() as u64 * self.spec.n_draws()
    }

    /// Grid points `N_g`.
    pub fn n_grid_points(&self) -> u64 {
        self.grid.len() as u64
    }

    /// Cases per chunk.
    pub fn chunk_size(&self) -> u64 {
        self.chunk
    }

    /// The number of chunks.
    pub fn n_chunks(&self) -> usize {
        self.n_cases().div_ceil(self.chunk) as usize
    }

    /// The case indices of chunk `c`.
    pub fn chunk_cases(&self, c: usize) -> std::ops::Range<u64> {
        let a = (c as u64 * self.chunk).min(self.n_cases());
        a..(a + self.chunk).min(self.n_cases())
    }

    /// The case ranges of every chunk.
    pub fn chunks(&self) -> Vec<std::ops::Range<u64>> {
        (0..self.n_chunks()).map(|c| self.chunk_cases(c)).collect()
    }

    /// The perturbed parameters, in draw order.
    pub fn params(&self) -> &[Param] {
        &self.params
    }

    /// The model hash written to sweep.json (FNV-1a 64 of the spacecraft's
    /// content and its `[linear]` / `[reduction]` tables).
    pub fn model_hash(&self) -> &str {
        &self.model_hash
    }

    /// The names of the named grids (model order).
    pub fn grid_names(&self) -> Vec<String> {
        let sc = self.study.spacecraft();
        self.grid_appendages
            .iter()
            .map(|&i| sc.appendages[i].name.clone())
            .collect()
    }

    /// The names of the scalar results, in [`CaseResult::scalars`] order:
    /// `f1_hz .. fK_hz` (modes), `reduced_order`, `reduced_error_bound`
    /// (reduced), the metrics of [`MetricsSpec::column_names`] then
    /// `sim_steps`, `sim_rhs_evaluations` (closed_loop).
    pub fn scalar_names(&self) -> Vec<String> {
        let mut n = Vec::new();
        if self.spec.outputs.contains(&OutputKind::Modes) {
            n.extend((1..=self.spec.n_frequencies).map(|k| format!("f{k}_hz")));
        }
        if self.reduction.is_some() {
            n.push("reduced_order".into());
            n.push("reduced_error_bound".into());
        }
        if let Some(cl) = &self.closed_loop {
            n.extend(cl.metrics.column_names());
            n.push("sim_steps".into());
            n.push("sim_rhs_evaluations".into());
        }
        n
    }

    /// The groups of the `participation` array's columns: `rigid` (v,
    /// omega), `hinges`, the body, then each appendage.
    pub fn participation_groups(&self) -> Vec<String> {
        let sc = self.study.spacecraft();
        let mut g = vec!["rigid".to_string(), "hinges".to_string()];
        g.extend(sc.body.iter().map(|b| b.name.clone()));
        g.extend(sc.appendages.iter().map(|a| a.name.clone()));
        g
    }

    /// Case `k`'s grid point, angles and drawn values (`k < n_cases`).
    pub fn case(&self, k: u64) -> Result<Case> {
        if k >= self.n_cases() {
            return Err(Error::invalid(
                "sweep",
                format!("case {k}: the sweep has {} cases", self.n_cases()),
            ));
        }
        let nd = self.spec.n_draws();
        let (g, d) = (k / nd, k % nd);
        let mut grid_index = vec![0; self.grid_sizes.len()];
        let mut r = g as usize;
        for (j, n) in self.grid_sizes.iter().enumerate().rev() {
            grid_index[j] = r % n;
            r /= n;
        }
        let values = self
            .params
            .iter()
            .enumerate()
            .map(|(p, par)| draw::draw(&par.dist, self.spec.seed, d, p))
            .collect();
        Ok(Case {
            case: k,
            grid_point: g,
            draw: d,
            grid_index,
            angles: self.grid[g as usize].clone(),
            values,
        })
    }

    /// The study of case `c`: the base one when nothing is perturbed, else a
    /// copy of its assembler with the drawn values applied.
    pub fn case_study(&self, c: &Case) -> std::result::Result<Study, String> {
        if self.params.is_empty() {
            return Ok(self.study.clone());
        }
        let mut asm: Assembler = (**self.study.assembler()).clone();
        for (p, v) in self.params.iter().zip(&c.values) {
            p.apply(&mut asm, v.clone()?)?;
        }
        Ok(self.study.with_assembler(Arc::new(asm)))
    }

    /// Compute case `k` (errors of the case are in its status; only a `k`
    /// out of range is an error).
    pub fn run_case(&self, k: u64) -> Result<CaseResult> {
        self.run_case_in(k, None)
    }

    /// [`Plan::run_case`], writing the case's simulation log into
    /// `log_dir/logs/` when `log_dir` is given and the spec has `logs = true`.
    fn run_case_in(&self, k: u64, log_dir: Option<&Path>) -> Result<CaseResult> {
        let case = self.case(k)?;
        let mut arrays = Vec::new();
        let mut scalars = Vec::new();
        let log_dir = log_dir.filter(|_| self.spec.logs);
        let status = self.compute(&case, log_dir, &mut scalars, &mut arrays);
        if status.is_err() {
            arrays.clear();
            scalars = vec![f64::NAN; self.scalar_names().len()];
        }
        Ok(CaseResult {
            case,
            status,
            scalars,
            arrays,
        })
    }

    fn compute(
        &self,
        case: &Case,
        log_dir: Option<&Path>,
        scalars: &mut Vec<f64>,
        arrays: &mut Vec<Array>,
    ) -> std::result::Result<(), String> {
        let e = |e: Error| e.to_string();
        // only the arrays the spec keeps are formed (`arrays`, docs/sweep.md)
        let keep = |name: &str| {
            self.spec
                .arrays
                .as_ref()
                .is_none_or(|k| k.iter().any(|a| a == name))
        };
        let study = self.case_study(case)?;
        let model = study.at_angles(&case.angles).map_err(e)?;
        if self.spec.outputs.contains(&OutputKind::Modes) {
            let modes = study.modes(&model).map_err(e)?;
            let elastic = &modes.frequencies_hz[modes.n_rigid..];
            scalars.extend(
                (0..self.spec.n_frequencies).map(|k| elastic.get(k).copied().unwrap_or(f64::NAN)),
            );
            if keep("frequencies_hz") {
                let f = &modes.frequencies_hz;
                arrays.push(Array {
                    name: "frequencies_hz".into(),
                    rows: 1,
                    cols: f.len(),
                    values: f.clone(),
                });
            }
            if keep("participation") {
                arrays.push(Array::from_matrix(
                    "participation",
                    &energy_shares(&model, &modes, study.spacecraft().body.is_some()),
                ));
            }
        }
        let mut state_space = |prefix: &str, ss: &crate::linear::StateSpace| {
            for (n, m) in [("A", &ss.A), ("B", &ss.B), ("C", &ss.C), ("D", &ss.D)] {
                let name = format!("{prefix}.{n}");
                if keep(&name) {
                    arrays.push(Array::from_matrix(&name, m));
                }
            }
        };
        if let Some(opts) = &self.linear {
            let lin = study
                .linearize(&case.angles, opts, Some(&model))
                .map_err(e)?;
            state_space("linear", &lin.state_space);
        }
        if let Some((rs, opts)) = &self.reduction {
            let (_, red) = study.reduce(&model, opts, rs).map_err(e)?;
            scalars.push(red.report.order as f64);
            scalars.push(red.report.error_bound.unwrap_or(f64::NAN));
            state_space("reduced", &red.model);
        }
        if let Some(cl) = &self.closed_loop {
            let mut setup = study
                .simulation(cl.scenario.clone(), Some(&case.angles))
                .map_err(e)?;
            let mut sink = MetricsSink::new(&cl.metrics, &setup).map_err(e)?;
            let cancel = AtomicBool::new(false);
            let stats = match log_dir {
                None => study.simulate(&mut setup, None, &mut sink, &mut |_, _| {}, &cancel),
                Some(dir) => {
                    let path = Self::log_path(dir, case.case);
                    let mut md = setup.metadata.clone();
                    md.insert("written_by".into(), "dasfa sweep".into());
                    md.insert("sweep_case".into(), case.case.to_string());
                    let mut log = McapSink::create(&path, md).map_err(e)?;
                    let r = study.simulate(
                        &mut setup,
                        None,
                        &mut Tee(&mut sink, &mut log),
                        &mut |_, _| {},
                        &cancel,
                    );
                    let msg = r.as_ref().err().map(|x| x.to_string());
                    log.finish(msg.as_deref(), Default::default()).map_err(e)?;
                    r
                }
            };
            let (stats, _) = stats.map_err(e)?;
            scalars.extend(sink.finish().columns().into_iter().map(|(_, v)| v));
            scalars.push(stats.steps as f64);
            scalars.push(stats.rhs_evaluations as f64);
        }
        Ok(())
    }

    /// The simulation log of case `k` in `dir` (`logs = true`).
    pub fn log_path(dir: &Path, k: u64) -> PathBuf {
        dir.join("logs").join(format!("case-{k:08}.mcap"))
    }

    /// The column names of the cases table.
    pub fn case_columns(&self) -> Vec<String> {
        let sc = self.study.spacecraft();
        let mut c = vec!["case".to_string(), "grid_point".into(), "draw".into()];
        c.extend(self.grid_names().iter().map(|n| format!("grid_index.{n}")));
        c.extend(
            sc.appendages
                .iter()
                .map(|a| format!("angle_deg.{}", a.name)),
        );
        c.extend(self.params.iter().map(|p| p.name.clone()));
        c.push("status".into());
        c.extend(self.scalar_names());
        c
    }

    /// The cases-table file of chunk `c` in `dir`.
    pub fn cases_path(dir: &Path, c: usize) -> PathBuf {
        dir.join("cases").join(format!("part-{c:05}.parquet"))
    }

    /// The arrays-table file of chunk `c` in `dir`.
    pub fn arrays_path(dir: &Path, c: usize) -> PathBuf {
        dir.join("arrays").join(format!("part-{c:05}.parquet"))
    }

    /// True when chunk `c`'s two files are in `dir` and the cases file holds
    /// the chunk's rows (the files are renamed into place complete; the
    /// arrays file is written first).
    pub fn chunk_complete(&self, dir: &Path, c: usize) -> bool {
        let n = self.chunk_cases(c);
        Self::arrays_path(dir, c).is_file()
            && row_count(&Self::cases_path(dir, c)).ok() == Some(n.end - n.start)
    }

    /// Compute chunk `c` and write its two files into `dir` (the arrays
    /// file first, then the cases file; each atomically). Deterministic and
    /// independent of every other chunk. Returns the chunk's failed cases.
    pub fn run_chunk(&self, c: usize, dir: &Path) -> Result<u64> {
        if c >= self.n_chunks() {
            return Err(Error::invalid(
                "sweep",
                format!("chunk {c}: the sweep has {} chunks", self.n_chunks()),
            ));
        }
        if self.spec.logs {
            let d = dir.join("logs");
            std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
        }
        let results = self
            .chunk_cases(c)
            .map(|k| self.run_case_in(k, Some(dir)))
            .collect::<Result<Vec<_>>>()?;
        let failed = results.iter().filter(|r| r.status.is_err()).count() as u64;
        for sub in ["cases", "arrays"] {
            let d = dir.join(sub);
            std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
        }
        let mut results = results;
        write_table(
            &Self::arrays_path(dir, c),
            &self.array_columns(&mut results),
        )?;
        write_table(&Self::cases_path(dir, c), &self.case_table(&results))?;
        Ok(failed)
    }

    fn case_table(&self, results: &[CaseResult]) -> Vec<Column> {
        let names = self.case_columns();
        let mut name = names.into_iter();
        let mut next = || name.next().unwrap_or_default();
        let mut cols = vec![
            Column::Int64(next(), results.iter().map(|r| r.case.case as i64).collect()),
            Column::Int64(
                next(),
                results.iter().map(|r| r.case.grid_point as i64).collect(),
            ),
            Column::Int64(next(), results.iter().map(|r| r.case.draw as i64).collect()),
        ];
        for j in 0..self.grid_sizes.len() {
            cols.push(Column::Int32(
                next(),
                results
                    .iter()
                    .map(|r| r.case.grid_index[j] as i32)
                    .collect(),
            ));
        }
        for a in 0..self.study.spacecraft().appendages.len() {
            cols.push(Column::Double(
                next(),
                results
                    .iter()
                    .map(|r| r.case.angles[a].to_degrees())
                    .collect(),
            ));
        }
        for p in 0..self.params.len() {
            cols.push(Column::Double(
                next(),
                results
                    .iter()
                    .map(|r| r.case.values[p].clone().unwrap_or(f64::NAN))
                    .collect(),
            ));
        }
        cols.push(Column::Text(
            next(),
            results
                .iter()
                .map(|r| match &r.status {
                    Ok(()) => "ok".to_string(),
                    Err(m) => m.clone(),
                })
                .collect(),
        ));
        for s in 0..self.scalar_names().len() {
            cols.push(Column::Double(
                next(),
                results.iter().map(|r| r.scalars[s]).collect(),
            ));
        }
        cols
    }

    /// The arrays table of `results`; their arrays' values move into it.
    fn array_columns(&self, results: &mut [CaseResult]) -> Vec<Column> {
        let (mut case, mut name, mut rows, mut cols, mut values) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for r in results {
            for a in &mut r.arrays {
                case.push(r.case.case as i64);
                name.push(a.name.clone());
                rows.push(a.rows as i32);
                cols.push(a.cols as i32);
                values.push(std::mem::take(&mut a.values));
            }
        }
        vec![
            Column::Int64("case".into(), case),
            Column::Text("name".into(), name),
            Column::Int32("rows".into(), rows),
            Column::Int32("cols".into(), cols),
            Column::DoubleList("values".into(), values),
        ]
    }

    /// sweep.json: what a reader needs and what a re-run compares.
    pub fn manifest(&self) -> serde_json::Value {
        let sc = self.study.spacecraft();
        serde_json::json!({
            "format": "dasfa-sweep-1",
            "dasfa_version": env!("CARGO_PKG_VERSION"),
            "model": sc.name,
            "model_hash_fnv1a64": self.model_hash,
            "spec": serde_json::to_value(&self.spec).unwrap_or(serde_json::Value::Null),
            "n_cases": self.n_cases(),
            "n_grid_points": self.n_grid_points(),
            "n_draws": self.spec.n_draws(),
            "chunk": self.chunk,
            "n_chunks": self.n_chunks(),
            "appendages": sc.appendages.iter().map(|a| &a.name).collect::<Vec<_>>(),
            "grids": self.grid_names(),
            "parameters": self.params.iter().map(|p| &p.name).collect::<Vec<_>>(),
            "case_columns": self.case_columns(),
            "scalars": self.scalar_names(),
            "participation_groups": self.participation_groups(),
            "files": { "cases": "cases/part-NNNNN.parquet", "arrays": "arrays/part-NNNNN.parquet" },
        })
    }

    /// Make `dir` ready for this sweep: write sweep.json, or check that the
    /// one there is this sweep's (same spec, chunk and model hash) so its
    /// complete chunks can be kept. Another sweep's directory is an error
    /// naming sweep.json unless `force`, which removes its parts.
    pub fn prepare(&self, dir: &Path, force: bool) -> Result<()> {
        let path = dir.join("sweep.json");
        let mine = self.manifest();
        if path.exists() {
            let same = match crate::io::json::read_json(&path) {
                Ok(old) => ["spec", "n_cases", "chunk", "model_hash_fnv1a64"]
                    .iter()
                    .all(|k| old.get(k) == mine.get(k)),
                Err(_) => false,
            };
            if !same {
                if !force {
                    return Err(Error::invalid(
                        path.display().to_string(),
                        "holds another sweep (its spec, chunk size or model differ): give another output directory, or --force to replace it",
                    ));
                }
                for sub in ["cases", "arrays", "logs"] {
                    let d = dir.join(sub);
                    if d.is_dir() {
                        std::fs::remove_dir_all(&d).map_err(|e| Error::io(&d, e))?;
                    }
                }
            }
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let text = crate::io::json::to_text(&path, &mine)?;
        crate::io::write_atomic(&path, |w| w.write_all(text.as_bytes()))
    }

    /// Run the sweep into `dir`: [`Plan::prepare`], then every chunk not
    /// complete on disk, on `jobs` threads (0: all cores), each thread
    /// taking the next chunk from a shared counter; results go to disk
    /// chunk by chunk, so memory does not grow with the case count.
    /// `progress` is called after each chunk (skipped ones included);
    /// `cancel` is polled between chunks (the run then ends with
    /// [`Error::Interrupted`], the chunks written so far kept).
    pub fn run(
        &self,
        dir: &Path,
        jobs: usize,
        force: bool,
        progress: &(dyn Fn(ChunkDone) + Sync),
        cancel: &AtomicBool,
    ) -> Result<RunSummary> {
        self.run_shard(dir, (0, 1), jobs, force, progress, cancel)
    }

    /// [`Plan::run`] on the chunks `c` with `c % count == index` only
    /// (`shard = (index, count)`, `index < count`): `count` runs of the
    /// same sweep, one per machine, share its chunks between them without
    /// computing any twice (`dasfa sweep --shard I/N`). Its summary counts
    /// this shard's cases.
    pub fn run_shard(
        &self,
        dir: &Path,
        shard: (usize, usize),
        jobs: usize,
        force: bool,
        progress: &(dyn Fn(ChunkDone) + Sync),
        cancel: &AtomicBool,
    ) -> Result<RunSummary> {
        let (index, count) = shard;
        if count == 0 || index >= count {
            return Err(Error::invalid(
                "sweep shard",
                format!("{index}/{count}: expected I/N with 0 <= I < N"),
            ));
        }
        self.prepare(dir, force)?;
        let mine: Vec<usize> = (0..self.n_chunks())
            .filter(|c| c % count == index)
            .collect();
        let n = mine.len();
        let jobs = if jobs == 0 {
            std::thread::available_parallelism().map_or(1, |j| j.get())
        } else {
            jobs
        }
        .clamp(1, n.max(1));
        let next = AtomicUsize::new(0);
        let summary = Mutex::new(RunSummary {
            cases: mine
                .iter()
                .map(|&c| {
                    let r = self.chunk_cases(c);
                    r.end - r.start
                })
                .sum(),
            ..Default::default()
        });
        let first_error: Mutex<Option<Error>> = Mutex::new(None);
        let stop = AtomicBool::new(false);
        std::thread::scope(|s| {
            for _ in 0..jobs {
                s.spawn(|| loop {
                    if stop.load(Ordering::Relaxed) || cancel.load(Ordering::Relaxed) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&c) = mine.get(i) else {
                        break;
                    };
                    let cases = {
                        let r = self.chunk_cases(c);
                        r.end - r.start
                    };
                    let done = if self.chunk_complete(dir, c) {
                        failed_in(&Self::cases_path(dir, c)).map(|failed| ChunkDone {
                            chunk: c,
                            cases,
                            failed,
                            skipped: true,
                        })
                    } else {
                        self.run_chunk(c, dir).map(|failed| ChunkDone {
                            chunk: c,
                            cases,
                            failed,
                            skipped: false,
                        })
                    };
                    match done {
                        Ok(d) => {
                            {
                                let mut s = summary.lock().unwrap_or_else(|e| e.into_inner());
                                s.failed += d.failed;
                                if d.skipped {
                                    s.chunks_skipped += 1;
                                } else {
                                    s.chunks_run += 1;
                                    s.cases_run += d.cases;
                                }
                            }
                            progress(d);
                        }
                        Err(e) => {
                            stop.store(true, Ordering::Relaxed);
                            first_error
                                .lock()
                                .unwrap_or_else(|e| e.into_inner())
                                .get_or_insert(e);
                            break;
                        }
                    }
                });
            }
        });
        if let Some(e) = first_error.into_inner().unwrap_or_else(|e| e.into_inner()) {
            return Err(e);
        }
        let s = summary.into_inner().unwrap_or_else(|e| e.into_inner());
        if cancel.load(Ordering::Relaxed) && s.chunks_run + s.chunks_skipped < n {
            return Err(Error::Interrupted {
                what: format!(
                    "sweep interrupted after {} of {n} chunks; run it again to finish (complete chunks are kept)",
                    s.chunks_run + s.chunks_skipped
                ),
            });
        }
        Ok(s)
    }
}

/// The failed cases of a complete chunk's cases file.
fn failed_in(path: &Path) -> Result<u64> {
    let t = read_table(path)?;
    let i = t
        .column("status")
        .ok_or_else(|| Error::parse(path, "parquet", "no `status` column"))?;
    Ok(t.rows
        .iter()
        .filter(|r| r[i].as_str() != Some("ok"))
        .count() as u64)
}

/// The kinetic-energy share of each coordinate group in each system mode
/// (n_modes x n_groups, groups as [`Plan::participation_groups`]): for the
/// mass-normalised mode `x` (`x^T M x = 1`) the share of group `G` is
/// `sum_{d in G} x_d (M x)_d`; the shares of a mode sum to 1 (a group can
/// be slightly negative where the coupling terms of `M` are). Driven
/// hinges are held and have no share.
pub fn energy_shares(model: &SystemModel, modes: &SystemModes, has_body: bool) -> DMatrix<f64> {
    let l = &model.layout;
    // group of each nu index: 0 rigid, 1 hinges, 2 the body (when the
    // spacecraft has one), then the appendages
    let body_col = 2;
    let app0 = if has_body { 3 } else { 2 };
    let ncols = app0 + l.appendages.len();
    let mut group = vec![0usize; l.n];
    for h in l.hinge.iter().flatten() {
        group[*h] = 1;
    }
    for d in l.body.clone() {
        group[d] = body_col;
    }
    for (i, r) in l.appendages.iter().enumerate() {
        for d in r.clone() {
            group[d] = app0 + i;
        }
    }
    let dofs = &modes.dofs;
    let M = DMatrix::from_fn(dofs.len(), dofs.len(), |i, j| {
        model.mass_matrix[(dofs[i], dofs[j])]
    });
    let Mx = &M * &modes.shapes;
    let nm = modes.shapes.ncols();
    let mut out = DMatrix::zeros(nm, ncols);
    for k in 0..nm {
        for (i, &d) in dofs.iter().enumerate() {
            out[(k, group[d])] += modes.shapes[(i, k)] * Mx[(i, k)];
        }
    }
    out
}

/// FNV-1a 64 of the study's content: the spacecraft (names, SI numbers,
/// modal data; not the files it came from), its `[linear]` and
/// `[reduction]` tables and the `closed_loop` scenario (not its path).
pub fn model_hash(study: &Study, scenario: Option<&Scenario>) -> String {
    let mut sc = study.spacecraft().clone();
    let anonymous = |d: &mut crate::modal::ModalData| {
        d.name.clear();
        d.origin.clear();
        d.notes.clear();
        d.edges.clear();
    };
    if let Some(b) = &mut sc.body {
        anonymous(&mut b.data);
    }
    for a in &mut sc.appendages {
        anonymous(&mut a.data);
    }
    let scenario = scenario.map(|s| {
        let mut s = s.clone();
        s.path = PathBuf::new();
        format!("{s:?}")
    });
    let tables = format!(
        "{:?}{:?}{scenario:?}",
        study.linear_table(),
        study.reduction_table()
    );
    crate::sim::input_hash([format!("{sc:?}").as_bytes(), tables.as_bytes()])
}

/// Both sinks get every sample: the metrics and the case's log.
struct Tee<'a>(&'a mut MetricsSink, &'a mut McapSink);

impl Sink for Tee<'_> {
    fn sample(&mut self, s: &Sample) -> Result<()> {
        self.0.sample(s)?;
        self.1.sample(s)
    }
}

/// The `closed_loop` output's scenario (`scenario`, relative to the sweep's
/// file) and metrics, checked on the first grid point: a node the scenario
/// does not log, a time after its end, a scenario that does not set up on
/// the model are errors of the sweep, not of every case.
fn closed_loop(
    study: &Study,
    spec: &SweepSpec,
    source: &SweepSource,
    grid: &[Vec<f64>],
) -> Result<ClosedLoop> {
    let loc = |e: Error| source.locate(e);
    let i = spec
        .outputs
        .iter()
        .position(|o| *o == OutputKind::ClosedLoop)
        .unwrap_or(0);
    let rel = spec.scenario.as_ref().ok_or_else(|| {
        loc(Error::spec(
            format!("sweep.outputs[{i}]"),
            "\"closed_loop\" needs `scenario = \"FILE\"` (a scenario file, docs/simulation.md)",
        ))
    })?;
    let path = source.resolve(rel);
    let scenario = load_scenario(&path).map_err(|e| match e {
        Error::Io { .. } => loc(Error::spec(
            "sweep.scenario",
            format!("cannot read the scenario: {e}"),
        )),
        e => e,
    })?;
    let metrics = spec.metrics.clone().unwrap_or_default();
    metrics.check().map_err(|e| match e {
        Error::Spec { key, message } => loc(Error::spec(format!("sweep.metrics.{key}"), message)),
        e => e,
    })?;
    let setup = study.simulation(scenario.clone(), grid.first().map(Vec::as_slice))?;
    MetricsSink::new(&metrics, &setup).map_err(|e| match e {
        Error::InvalidData {
            source_name: what,
            message,
        } if what.starts_with("metrics.") => loc(Error::spec(format!("sweep.{what}"), message)),
        e => e,
    })?;
    Ok(ClosedLoop { scenario, metrics })
}
