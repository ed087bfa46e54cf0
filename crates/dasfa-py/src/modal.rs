//! `ModalData`, `Invariants`, `Completeness` and the file readers.
#![allow(non_snake_case)]

use std::path::PathBuf;
use std::sync::Arc;

use dasfa_core::io::{self, ModalSource};
use dasfa_core::modal::{self, GridId, ModalData, ModeShapes};
use dasfa_core::units::UnitSystem;
use nalgebra::Vector3;
use numpy::PyArrayDyn;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyInt};

use crate::convert::{
    array, mat3, matrix, read_array, read_ids, read_point, vec3, vector, Ext, PyArr,
};
use crate::errors::{invalid_as_value_error, BindResult};

/// Modal data of one component: nodes, lumped masses, clamped nodes and
/// fixed-interface (clamped) modes, SI, in the component's own frame.
///
/// Made by `ModalData.from_arrays(...)`, `read_modal(path)` or
/// `read_nastran(path, bdf=...)`. Immutable; every array property returns a
/// new float64 C-contiguous array (a copy).
#[pyclass(frozen, module = "dasfa", name = "ModalData")]
pub struct PyModalData {
    pub(crate) inner: Arc<ModalData>,
}

impl PyModalData {
    pub(crate) fn new(data: ModalData) -> Self {
        PyModalData {
            inner: Arc::new(data),
        }
    }
}

/// `units = {length = "mm", mass = "t", wtmass = 1.0}` as in model.toml.
pub(crate) fn read_units(ob: &Bound<'_, PyAny>, arg: &str) -> PyResult<UnitSystem> {
    let d = ob.cast::<PyDict>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{arg}: expected a dict like {{'length': 'mm', 'mass': 't'}}"
        ))
    })?;
    let mut u = UnitSystem::SI;
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        match key.as_str() {
            "length" => {
                let s: String = v.extract()?;
                u.length = s
                    .parse()
                    .map_err(|m: String| PyValueError::new_err(format!("{arg}.length: {m}")))?;
            }
            "mass" => {
                let s: String = v.extract()?;
                u.mass = s
                    .parse()
                    .map_err(|m: String| PyValueError::new_err(format!("{arg}.mass: {m}")))?;
            }
            "wtmass" => {
                let w: f64 = v.extract()?;
                if !(w.is_finite() && w > 0.0) {
                    return Err(PyValueError::new_err(format!(
                        "{arg}.wtmass: is {w}, expected > 0"
                    )));
                }
                u.wtmass = w;
            }
            other => {
                return Err(PyValueError::new_err(format!(
                    "{arg}: unknown key `{other}`; expected `length`, `mass` and `wtmass`"
                )))
            }
        }
    }
    Ok(u)
}

/// The reference point of `invariants()` / `completeness()`: `None` is the
/// clamped node when there is exactly one, else the origin; an `int` is a grid
/// id; anything else a `(3,)` point in m.
fn reference_point(data: &ModalData, ob: Option<&Bound<'_, PyAny>>) -> PyResult<Vector3<f64>> {
    match ob {
        None => Ok(match data.clamped.as_slice() {
            [g] => data
                .node_index(*g)
                .map(|j| data.positions[j])
                .unwrap_or_else(Vector3::zeros),
            _ => Vector3::zeros(),
        }),
        Some(o) if o.is_instance_of::<PyInt>() => {
            let id: u32 = o.extract().map_err(|_| {
                PyValueError::new_err("reference_point: a grid id must be a non-negative integer")
            })?;
            let j = data.node_index(GridId(id)).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "reference_point: grid {id} is not among the nodes of {}",
                    data.name
                ))
            })?;
            Ok(data.positions[j])
        }
        Some(o) => read_point(o, "reference_point"),
    }
}

#[pymethods]
impl PyModalData {
    /// Modal data from arrays: the way in for any FE code.
    ///
    /// Arguments (array-likes of numbers, any dtype castable to float64, any
    /// memory order; the arrays are copied):
    ///
    /// - `positions`: `(n_nodes, 3)` node positions in the component frame.
    /// - `masses`: `(n_nodes,)` lumped masses (>= 0).
    /// - `modes`: `(n_modes, n_nodes, 6)` mass-normalised fixed-interface
    ///   mode shapes (`Phi^T M Phi = I`): `Tx, Ty, Tz` per unit modal
    ///   coordinate, then `Rx, Ry, Rz` (rad).
    /// - `frequencies_hz`: `(n_modes,)` natural frequencies, Hz (> 0).
    /// - `node_ids`: `(n_nodes,)` grid ids (default 1..n_nodes).
    /// - `rotary_inertia`: `(n_nodes, 3, 3)` nodal rotary inertias about each node.
    /// - `clamped`: grid ids of the clamped (interface) nodes; their mass is
    ///   left out of `m_free`, `J_free` (Hughes completeness).
    /// - `damping`: `(n_modes,)` modal damping ratios.
    /// - `mode_ids`: `(n_modes,)` mode numbers as in the source (default 1..n_modes).
    /// - `name`: a name for messages and reports.
    /// - `units`: the units of the arrays, `{'length': 'mm', 'mass': 't'}`
    ///   (as model.toml's `units`); converted to SI here. Default SI.
    ///
    /// Raises `ValueError` for a wrong shape or a bad value (the message names
    /// the argument, or the node / mode).
    #[staticmethod]
    #[pyo3(signature = (positions, masses, modes, frequencies_hz, *, node_ids=None, rotary_inertia=None, clamped=None, damping=None, mode_ids=None, name=None, units=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        py: Python<'_>,
        positions: &Bound<'_, PyAny>,
        masses: &Bound<'_, PyAny>,
        modes: &Bound<'_, PyAny>,
        frequencies_hz: &Bound<'_, PyAny>,
        node_ids: Option<&Bound<'_, PyAny>>,
        rotary_inertia: Option<&Bound<'_, PyAny>>,
        clamped: Option<&Bound<'_, PyAny>>,
        damping: Option<&Bound<'_, PyAny>>,
        mode_ids: Option<&Bound<'_, PyAny>>,
        name: Option<String>,
        units: Option<&Bound<'_, PyAny>>,
    ) -> BindResult<Self> {
        let (ps, pos) = read_array(
            positions,
            "positions",
            &[Ext::Any("n_nodes"), Ext::Is(3, "")],
        )?;
        let nn = ps[0];
        let (_, m) = read_array(masses, "masses", &[Ext::Is(nn, "n_nodes")])?;
        let (fs, f) = read_array(frequencies_hz, "frequencies_hz", &[Ext::Any("n_modes")])?;
        let n = fs[0];
        let (_, shapes) = read_array(
            modes,
            "modes",
            &[
                Ext::Is(n, "n_modes"),
                Ext::Is(nn, "n_nodes"),
                Ext::Is(6, ""),
            ],
        )?;
        let ids: Vec<GridId> = match node_ids {
            None => (1..=nn as u32).map(GridId).collect(),
            Some(o) => read_ids(o, "node_ids", Some((nn, "n_nodes")))?
                .into_iter()
                .map(GridId)
                .collect(),
        };
        let rot = match rotary_inertia {
            None => None,
            Some(o) => {
                let (_, v) = read_array(
                    o,
                    "rotary_inertia",
                    &[Ext::Is(nn, "n_nodes"), Ext::Is(3, ""), Ext::Is(3, "")],
                )?;
                Some(v.chunks_exact(9).map(mat3).collect())
            }
        };
        let clamped: Vec<GridId> = match clamped {
            None => Vec::new(),
            Some(o) => read_ids(o, "clamped", None)?
                .into_iter()
                .map(GridId)
                .collect(),
        };
        let damping = match damping {
            None => None,
            Some(o) => Some(read_array(o, "damping", &[Ext::Is(n, "n_modes")])?.1),
        };
        let mode_ids = match mode_ids {
            None => (1..=n as u32).collect(),
            Some(o) => read_ids(o, "mode_ids", Some((n, "n_modes")))?,
        };
        let units = match units {
            None => UnitSystem::SI,
            Some(u) => read_units(u, "units")?,
        };
        let name = name.unwrap_or_else(|| "arrays".into());
        let mut data = ModalData {
            name: name.clone(),
            origin: format!("arrays ({name})"),
            node_ids: ids,
            positions: pos
                .chunks_exact(3)
                .map(|c| Vector3::new(c[0], c[1], c[2]))
                .collect(),
            masses: Some(m),
            rotary_inertia: rot,
            clamped,
            mode_ids,
            frequencies_hz: f,
            damping,
            shapes: Some(ModeShapes::new(n, nn, shapes).map_err(PyValueError::new_err)?),
            ..Default::default()
        };
        py.detach(|| data.validate())
            .map_err(invalid_as_value_error)?;
        data.convert_to_si(&units);
        Ok(PyModalData::new(data))
    }

    /// Write the open modal format (JSON; with `npy`, big arrays in `.npy` files beside it).
    #[pyo3(signature = (path, *, npy=false))]
    fn write(&self, py: Python<'_>, path: PathBuf, npy: bool) -> BindResult<()> {
        let data = self.inner.clone();
        py.detach(|| io::open::write_open(&data, &path, npy))?;
        Ok(())
    }

    /// The invariants m, s, J, L, H about a reference point.
    ///
    /// `reference_point`: a `(3,)` point (m, component frame), a grid id
    /// (`int`), or None: the clamped node when exactly one node is clamped,
    /// else the origin. Nodal masses and shapes are used when present, else
    /// the rigid mass matrix and participation factors of the source.
    #[pyo3(signature = (reference_point=None))]
    fn invariants(
        &self,
        py: Python<'_>,
        reference_point: Option<&Bound<'_, PyAny>>,
    ) -> BindResult<PyInvariants> {
        let p = self::reference_point(&self.inner, reference_point)?;
        let data = self.inner.clone();
        let inv = py.detach(|| data.invariants(&p))?;
        Ok(PyInvariants {
            inner: Arc::new(inv),
        })
    }

    /// Inertia completeness (Hughes) of the modes about a reference point
    /// (as for `invariants`; meaningful about the clamp).
    #[pyo3(signature = (reference_point=None))]
    fn completeness(
        &self,
        py: Python<'_>,
        reference_point: Option<&Bound<'_, PyAny>>,
    ) -> BindResult<PyCompleteness> {
        Ok(self.invariants(py, reference_point)?.completeness())
    }

    /// A copy keeping only the listed modes (0-based indices, in the order given).
    fn select_modes(&self, indices: Vec<usize>) -> PyResult<Self> {
        let n = self.inner.n_modes();
        if let Some(k) = indices.iter().find(|k| **k >= n) {
            return Err(PyValueError::new_err(format!(
                "select_modes: index {k} out of range for {n} modes"
            )));
        }
        Ok(PyModalData::new(self.inner.select_modes(&indices)))
    }

    /// Component name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Where the data came from (reader and file).
    #[getter]
    fn origin(&self) -> String {
        self.inner.origin.clone()
    }

    /// Remarks made while reading (unit conversion, renormalisation, ...).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.inner.notes.clone()
    }

    /// Number of nodes.
    #[getter]
    fn n_nodes(&self) -> usize {
        self.inner.n_nodes()
    }

    /// Number of modes.
    #[getter]
    fn n_modes(&self) -> usize {
        self.inner.n_modes()
    }

    /// Node (grid) ids, `(n_nodes,)` list.
    #[getter]
    fn node_ids(&self) -> Vec<u32> {
        self.inner.node_ids.iter().map(|g| g.0).collect()
    }

    /// Node positions, m, `(n_nodes, 3)` (a copy).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        let v: Vec<f64> = self
            .inner
            .positions
            .iter()
            .flat_map(|p| [p.x, p.y, p.z])
            .collect();
        array(py, &[self.inner.n_nodes(), 3], v)
    }

    /// Lumped masses, kg, `(n_nodes,)` (a copy), or None.
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArrayDyn<f64>>>> {
        self.inner
            .masses
            .as_ref()
            .map(|m| vector(py, m))
            .transpose()
    }

    /// Nodal rotary inertias, kg m^2, `(n_nodes, 3, 3)` (a copy), or None.
    #[getter]
    fn rotary_inertia<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyArrayDyn<f64>>>> {
        self.inner
            .rotary_inertia
            .as_ref()
            .map(|r| {
                let v: Vec<f64> = r
                    .iter()
                    .flat_map(|J| (0..9).map(move |i| J[(i / 3, i % 3)]))
                    .collect();
                array(py, &[r.len(), 3, 3], v)
            })
            .transpose()
    }

    /// Grid ids of the clamped (interface) nodes.
    #[getter]
    fn clamped(&self) -> Vec<u32> {
        self.inner.clamped.iter().map(|g| g.0).collect()
    }

    /// Mode ids as in the source (1-based).
    #[getter]
    fn mode_ids(&self) -> Vec<u32> {
        self.inner.mode_ids.clone()
    }

    /// Natural frequencies, Hz, `(n_modes,)` (a copy).
    #[getter]
    fn frequencies_hz<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vector(py, &self.inner.frequencies_hz)
    }

    /// Modal damping ratios, `(n_modes,)` (a copy), or None.
    #[getter]
    fn damping<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArrayDyn<f64>>>> {
        self.inner
            .damping
            .as_ref()
            .map(|z| vector(py, z))
            .transpose()
    }

    /// Mass-normalised mode shapes `(n_modes, n_nodes, 6)` (a copy), or None.
    #[getter]
    fn modes<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArrayDyn<f64>>>> {
        self.inner
            .shapes
            .as_ref()
            .map(|s| array(py, &[s.n_modes(), s.n_nodes(), 6], s.as_slice().to_vec()))
            .transpose()
    }

    /// Rigid mass matrix from the source (GPWG) as `{'reference_point': (3,), 'matrix': (6, 6)}`, or None.
    #[getter]
    fn rigid_mass<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner
            .rigid_mass
            .as_ref()
            .map(|r| {
                let d = PyDict::new(py);
                d.set_item("reference_point", vec3(py, &r.reference_point)?)?;
                d.set_item("matrix", matrix(py, &r.matrix)?)?;
                Ok(d)
            })
            .transpose()
    }

    /// Participation factors from the source (MEFFMASS) as `{'reference_point': (3,), 'factors': (6, n_modes)}`, or None.
    #[getter]
    fn participation<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner
            .participation
            .as_ref()
            .map(|p| {
                let d = PyDict::new(py);
                d.set_item("reference_point", vec3(py, &p.reference_point)?)?;
                d.set_item("factors", matrix(py, &p.factors)?)?;
                Ok(d)
            })
            .transpose()
    }

    fn __repr__(&self) -> String {
        let d = &self.inner;
        let f = &d.frequencies_hz;
        let range = match (f.first(), f.last()) {
            (Some(a), Some(b)) => format!(", {a:.4}..{b:.4} Hz"),
            _ => String::new(),
        };
        format!(
            "ModalData('{}', n_nodes={}, n_modes={}{range})",
            d.name,
            d.n_nodes(),
            d.n_modes()
        )
    }
}

/// The hybrid-coordinate invariants of a component about a reference point
/// (docs/theory.md section 2): m, s, J, L, H, Omega. Array properties are copies.
#[pyclass(frozen, module = "dasfa", name = "Invariants")]
pub struct PyInvariants {
    pub(crate) inner: Arc<modal::Invariants>,
}

#[pymethods]
impl PyInvariants {
    /// The point the invariants are about, m, `(3,)`.
    #[getter]
    fn reference_point<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vec3(py, &self.inner.reference_point)
    }

    /// Total mass m, kg.
    #[getter]
    fn m(&self) -> f64 {
        self.inner.m
    }

    /// First moment s = sum m_j rho_j, kg m, `(3,)`.
    #[getter]
    fn s<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vec3(py, &self.inner.s)
    }

    /// Inertia J about the reference point, kg m^2, `(3, 3)`.
    #[getter]
    fn J<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.inner.J)
    }

    /// Translational participation L, kg^0.5, `(3, n_modes)`.
    #[getter]
    fn L<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.inner.L)
    }

    /// Rotational participation H about the reference point, kg^0.5 m, `(3, n_modes)`.
    #[getter]
    fn H<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.inner.H)
    }

    /// Natural frequencies Omega, rad/s, `(n_modes,)`.
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vector(py, &self.inner.omega)
    }

    /// Mass of the unclamped nodes m_free, kg.
    #[getter]
    fn m_free(&self) -> f64 {
        self.inner.m_free
    }

    /// Inertia of the unclamped nodes about the reference point J_free, kg m^2, `(3, 3)`.
    #[getter]
    fn J_free<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.inner.J_free)
    }

    /// Generalised mass of each mode with the lumped masses, `(n_modes,)` (1 for mass-normalised shapes; empty from participation factors).
    #[getter]
    fn generalized_mass<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vector(py, &self.inner.generalized_mass)
    }

    /// `"lumped"` or `"rigid_and_participation"`.
    #[getter]
    fn source(&self) -> &'static str {
        match self.inner.source {
            modal::InvariantSource::Lumped => "lumped",
            modal::InvariantSource::RigidAndParticipation => "rigid_and_participation",
        }
    }

    /// Number of modes.
    #[getter]
    fn n_modes(&self) -> usize {
        self.inner.n_modes()
    }

    /// The same invariants about another point (same axes).
    fn about(&self, point: &Bound<'_, PyAny>) -> PyResult<PyInvariants> {
        let p = read_point(point, "point")?;
        Ok(PyInvariants {
            inner: Arc::new(self.inner.about(&p)),
        })
    }

    /// Inertia completeness (Hughes) of these modes.
    pub(crate) fn completeness(&self) -> PyCompleteness {
        PyCompleteness {
            inner: Arc::new(self.inner.completeness()),
        }
    }

    fn __repr__(&self) -> String {
        let i = &self.inner;
        let p = i.reference_point;
        format!(
            "Invariants(m={:.6} kg, n_modes={}, about [{:.4}, {:.4}, {:.4}] m)",
            i.m,
            i.n_modes(),
            p.x,
            p.y,
            p.z
        )
    }
}

/// Inertia completeness (Hughes) per axis, and per mode.
#[pyclass(frozen, module = "dasfa", name = "Completeness")]
pub struct PyCompleteness {
    pub(crate) inner: Arc<modal::Completeness>,
}

#[pymethods]
impl PyCompleteness {
    /// sum_k L_ak^2 / m_free for a = x, y, z, `(3,)`.
    #[getter]
    fn translation<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vector(py, &self.inner.translation)
    }

    /// sum_k H_ak^2 / J_free,aa for a = x, y, z, `(3,)`.
    #[getter]
    fn rotation<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vector(py, &self.inner.rotation)
    }

    /// Effective-mass fraction of each mode on each axis (Tx, Ty, Tz, Rx, Ry, Rz), `(n_modes, 6)`.
    #[getter]
    fn mode_fractions<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        let v: Vec<f64> = self
            .inner
            .mode_fractions
            .iter()
            .flatten()
            .copied()
            .collect();
        array(py, &[self.inner.mode_fractions.len(), 6], v)
    }

    fn __repr__(&self) -> String {
        let c = &self.inner;
        format!(
            "Completeness(translation=[{:.4}, {:.4}, {:.4}], rotation=[{:.4}, {:.4}, {:.4}])",
            c.translation[0],
            c.translation[1],
            c.translation[2],
            c.rotation[0],
            c.rotation[1],
            c.rotation[2]
        )
    }
}

/// Read a modal file, choosing the reader by extension: `.json` (the open
/// modal format, docs/modal-format.md), or NASTRAN `.f06`, `.pch`, `.op2`
/// (see `read_nastran` to give the bulk-data deck). Converted to SI.
///
/// Raises `FileNotFoundError` for a missing file and `ParseError` (file,
/// line or key) for malformed content.
#[pyfunction]
pub fn read_modal(py: Python<'_>, path: PathBuf) -> BindResult<PyModalData> {
    let src = ModalSource {
        path,
        ..Default::default()
    };
    let data = py.detach(|| io::read_modal(&src))?;
    Ok(PyModalData::new(data))
}

/// Read NASTRAN SOL 103 results (.f06, .pch, .op2) with their bulk-data deck.
///
/// `bdf`: the bulk-data deck (node positions, masses, coordinate systems);
/// `subcase`: the SOL 103 subcase (default the first); `units`: the deck's
/// units when it does not say, `{'length': 'mm', 'mass': 't', 'wtmass': 1.0}`.
/// Routed through the same reader as model.toml's `modal = {path, bdf}`.
/// Raises `FileNotFoundError` for a missing file and `ParseError` (file,
/// line or record) for malformed content or a missing table.
#[pyfunction]
#[pyo3(signature = (path, bdf=None, *, subcase=None, units=None))]
pub fn read_nastran(
    py: Python<'_>,
    path: PathBuf,
    bdf: Option<PathBuf>,
    subcase: Option<u32>,
    units: Option<&Bound<'_, PyAny>>,
) -> BindResult<PyModalData> {
    let units = units.map(|u| read_units(u, "units")).transpose()?;
    let src = ModalSource {
        path,
        bdf,
        subcase,
        default_units: units,
        // `units=` is the caller's statement for this file, not a fallback
        default_units_stated: true,
        ..Default::default()
    };
    let data = py.detach(|| io::read_modal(&src))?;
    Ok(PyModalData::new(data))
}
