//! Plain data read from NASTRAN results files, before any physics.

use std::path::PathBuf;

use nalgebra::Matrix6;

use super::bdf::Deck;

/// Which results file a [`NastranResults`] came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// The print file.
    F06,
    /// The punch file.
    Pch,
    /// OUTPUT2 binary.
    Op2,
}

/// One row of the REAL EIGENVALUES table (LAMA), in the file's units.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EigenvalueRow {
    /// MODE NO.
    pub mode: u32,
    /// EXTRACTION ORDER.
    pub order: u32,
    /// `lambda = omega^2`, rad^2/s^2.
    pub eigenvalue: f64,
    /// `omega`, rad/s.
    pub radians: f64,
    /// `f`, Hz.
    pub cycles: f64,
    /// Generalized mass `phi^T M phi`, file mass units.
    pub generalized_mass: f64,
    /// Generalized stiffness.
    pub generalized_stiffness: f64,
}

/// Point type of an eigenvector row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum PointKind {
    /// Grid point (six DOFs).
    Grid,
    /// Scalar point (one DOF).
    Scalar,
    /// Extra, modal or other point (op2 code or print letter).
    Other(u8),
}

/// One eigenvector (all points of one mode), in each grid's CD frame
/// unless [`NastranResults::vectors_in_basic`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Eigenvector {
    /// Mode number.
    pub mode: u32,
    /// Eigenvalue printed with the vector (rad^2/s^2), if any.
    pub eigenvalue: Option<f64>,
    /// Point ids, in file order.
    pub ids: Vec<u32>,
    /// Point kinds.
    pub kinds: Vec<PointKind>,
    /// T1 T2 T3 R1 R2 R3 per point (a scalar point has its value in slot 0).
    /// Empty when the values are single precision (see `values32`).
    pub values: Vec<[f64; 6]>,
    /// The same, as stored by a 32-bit op2 (float32): kept in single
    /// precision to halve the memory of large files. Read with [`Eigenvector::value`].
    pub values32: Vec<[f32; 6]>,
    /// The CD system printed beside each point (MYSTRAN prints it), if any.
    pub cd: Option<Vec<u32>>,
}

impl Eigenvector {
    /// The six values of point `p` (in file order), as f64.
    pub fn value(&self, p: usize) -> [f64; 6] {
        if self.values32.is_empty() {
            self.values[p]
        } else {
            self.values32[p].map(f64::from)
        }
    }
}

/// GRID POINT WEIGHT GENERATOR output (OGPWG), input mass units (no WTMASS).
#[derive(Debug, Clone, PartialEq)]
pub struct GridPointWeight {
    /// Reference grid (0 = basic origin).
    pub reference_grid: u32,
    /// MO: the 6x6 rigid-body mass matrix about the reference point, basic axes.
    pub mo: Matrix6<f64>,
    /// True when `mo` already includes PARAM,WTMASS (the op2 MEFFMASS matrix
    /// RBMASSS, built from the scaled mass matrix); false for GPWG output.
    pub wtmass_applied: bool,
}

/// A DMAP matrix read from an op2 (the MEFFMASS matrices MPFACS, MEFMASS,
/// RBMASSS, EFMASSS, ...): dense, column-major, in the file's units.
#[derive(Debug, Clone, PartialEq)]
pub struct Op2Matrix {
    /// Matrix name.
    pub name: String,
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// `nrows * ncols` values, column after column (missing terms are zero).
    pub values: Vec<f64>,
}

impl Op2Matrix {
    /// Entry `(i, j)`, 0-based.
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.values[j * self.nrows + i]
    }
}

/// MODAL PARTICIPATION FACTORS (MEFFMASS / MPFACTOR output) of one subcase.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticipationTable {
    /// Reference grid of the rotational factors (0 = basic origin), when the file says.
    pub reference_grid: Option<u32>,
    /// Mode numbers.
    pub modes: Vec<u32>,
    /// `Gamma = phi^T M D / m_gen` per mode, rows T1..R3, basic axes.
    pub factors: Vec<[f64; 6]>,
}

/// The results of one subcase.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Subcase {
    /// Subcase id (1 when the file has none).
    pub id: u32,
    /// REAL EIGENVALUES / LAMA rows.
    pub eigenvalues: Vec<EigenvalueRow>,
    /// Eigenvectors by mode, merged across page breaks.
    pub vectors: Vec<Eigenvector>,
    /// Participation factors, if printed.
    pub participation: Option<ParticipationTable>,
}

/// Everything read from one results file.
#[derive(Debug, Clone)]
pub struct NastranResults {
    /// The file.
    pub path: PathBuf,
    /// Its format.
    pub format: Format,
    /// Solver name and version when the file says (`MSC.NASTRAN 6/17/05`, `NX8.0`).
    pub solver: Option<String>,
    /// Run date when the file says.
    pub date: Option<String>,
    /// Subcases in file order.
    pub subcases: Vec<Subcase>,
    /// Grid point weight generator output, if any.
    pub gpwg: Option<GridPointWeight>,
    /// Names of the tables found (f06 titles, op2 table names, pch result types).
    pub tables: Vec<String>,
    /// True when the vectors are in basic (BOUGV1, OPHIG), not CD.
    pub vectors_in_basic: bool,
    /// Geometry carried by the file itself (op2 GEOM1/GEOM2, PVT0 params).
    pub geometry: Option<Deck>,
    /// Remarks made while reading.
    pub notes: Vec<String>,
    /// The MEFFMASS matrices of an op2 (MPFACS, MEFMASS, RBMASSS, ...), by name.
    pub matrices: Vec<Op2Matrix>,
}

impl NastranResults {
    /// An empty result for `path`.
    pub fn new(path: PathBuf, format: Format) -> Self {
        NastranResults {
            path,
            format,
            solver: None,
            date: None,
            subcases: Vec::new(),
            gpwg: None,
            tables: Vec::new(),
            vectors_in_basic: false,
            geometry: None,
            notes: Vec::new(),
            matrices: Vec::new(),
        }
    }

    /// The subcase with `id`, created at the end if absent.
    pub fn subcase_mut(&mut self, id: u32) -> &mut Subcase {
        let i = match self.subcases.iter().position(|s| s.id == id) {
            Some(i) => i,
            None => {
                self.subcases.push(Subcase {
                    id,
                    ..Default::default()
                });
                self.subcases.len() - 1
            }
        };
        &mut self.subcases[i]
    }

    /// The matrix `name`, if read.
    pub fn matrix(&self, name: &str) -> Option<&Op2Matrix> {
        self.matrices.iter().find(|m| m.name == name)
    }

    /// Record a table name once.
    pub fn saw(&mut self, table: &str) {
        if !self.tables.iter().any(|t| t == table) {
            self.tables.push(table.to_string());
        }
    }
}

/// Add an eigenvector block to a subcase, merging it into the previous one
/// when it continues the same mode (a page break).
pub fn push_vector(sc: &mut Subcase, v: Eigenvector) {
    if let Some(last) = sc.vectors.last_mut() {
        if last.mode == v.mode {
            last.ids.extend(v.ids);
            last.kinds.extend(v.kinds);
            last.values.extend(v.values);
            last.values32.extend(v.values32);
            match (&mut last.cd, v.cd) {
                (Some(a), Some(b)) => a.extend(b),
                (a, _) => *a = None,
            }
            return;
        }
    }
    sc.vectors.push(v);
}
