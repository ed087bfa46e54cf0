//! Frequency responses of the full and reduced models and the measured
//! reduction error (what the report prints beside the bound).
#![allow(non_snake_case)]

use faer::linalg::solvers::Solve;
use faer::{c64, Mat};
use serde::Serialize;

use super::modal::{ModalSystem, Realization};
use crate::error::{Error, Result};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// Error of one input/output pair over the frequency grid.
#[derive(Debug, Clone, Serialize)]
pub struct PairError {
    /// Input name.
    pub input: String,
    /// Output name.
    pub output: String,
    /// `max_f |G_ij - G_r,ij| / |G_ij|` (full model, rigid part included), or
    /// `None` when the channel is identically zero.
    pub max_relative_error: Option<f64>,
    /// Frequency of that maximum, Hz.
    pub at_hz: f64,
    /// `max_f |G_ij - G_r,ij|` (output unit per input unit).
    pub max_abs_error: f64,
    /// `max_f |G_ij - G_r,ij| / max_f |G_ij|`: the error relative to the
    /// channel's peak (pointwise relative errors are large near anti-resonances).
    pub peak_relative_error: Option<f64>,
    /// Static-gain error of the elastic part, `|dG_ij(0)| / |G_flex,ij(0)|`
    /// (`None` when the elastic static gain of the pair is zero).
    pub dc_gain_error: Option<f64>,
}

/// The measured error of a reduced model.
#[derive(Debug, Clone, Serialize)]
pub struct MeasuredError {
    /// Lowest grid frequency, Hz.
    pub f_min_hz: f64,
    /// Highest grid frequency, Hz (10x the highest kept mode).
    pub f_max_hz: f64,
    /// Number of grid points (log spaced, plus every mode frequency in range).
    pub n_points: usize,
    /// `max_f sigma_max(G(jw) - G_r(jw))` on the grid: the H-infinity error
    /// (the rigid part is kept exactly, so this is the elastic part's error).
    pub hinf_error: f64,
    /// Frequency of the H-infinity error, Hz.
    pub hinf_at_hz: f64,
    /// `max_f sigma_max(G_flex(jw))` on the grid, for scale.
    pub hinf_flex: f64,
    /// `|G_flex(0) - G_r,flex(0)|_F / |G_flex(0)|_F`.
    pub dc_gain_error: f64,
    /// Per input/output pair.
    pub pairs: Vec<PairError>,
}

/// Evaluator of the full elastic response `G_flex(s)`.
enum Full<'a> {
    Modal(&'a ModalSystem),
    Eigen {
        CV: Mat<c64>,
        VB: Mat<c64>,
        lam: Vec<c64>,
    },
}

impl<'a> Full<'a> {
    fn new(sys: &'a ModalSystem) -> Result<Full<'a>> {
        if sys.coupling.is_none() {
            return Ok(Full::Modal(sys));
        }
        let all: Vec<usize> = (0..sys.n_flex()).collect();
        let real = sys.realization(&all);
        let n = real.A.nrows();
        let evd = real.A.eigen().map_err(|e| {
            Error::numerical(
                "frequency response",
                format!("eigen-solution did not converge ({e:?})"),
            )
        })?;
        let V = evd.U().to_owned();
        let lam = (0..n).map(|i| evd.S()[i]).collect();
        let Bc = Mat::<c64>::from_fn(n, real.B.ncols(), |i, j| c64::new(real.B[(i, j)], 0.0));
        let Cc = Mat::<c64>::from_fn(real.C.nrows(), n, |i, j| c64::new(real.C[(i, j)], 0.0));
        let VB = V.partial_piv_lu().solve(&Bc);
        Ok(Full::Eigen {
            CV: &Cc * &V,
            VB,
            lam,
        })
    }

    fn eval(&self, w: f64, p: usize, m: usize) -> Mat<c64> {
        let s = c64::new(0.0, w);
        let mut G = Mat::<c64>::zeros(p, m);
        match self {
            Full::Modal(sys) => {
                for i in 0..sys.n_flex() {
                    let wi = sys.omega[i];
                    let den = s * s + s * (2.0 * sys.zeta[i] * wi) + wi * wi;
                    let inv = c64::new(1.0, 0.0) / den;
                    for y in 0..p {
                        let c = (s * sys.cv[(y, i)] + sys.cq[(y, i)]) * inv;
                        for u in 0..m {
                            G[(y, u)] += c * sys.b[(i, u)];
                        }
                    }
                }
            }
            Full::Eigen { CV, VB, lam } => {
                for (k, l) in lam.iter().enumerate() {
                    let inv = c64::new(1.0, 0.0) / (s - l);
                    for y in 0..p {
                        let c = CV[(y, k)] * inv;
                        for u in 0..m {
                            G[(y, u)] += c * VB[(k, u)];
                        }
                    }
                }
            }
        }
        G
    }
}

fn eval_realization(r: &Realization, w: f64) -> Mat<c64> {
    let n = r.A.nrows();
    let (p, m) = (r.C.nrows(), r.B.ncols());
    let mut G = Mat::<c64>::from_fn(p, m, |i, j| c64::new(r.D[(i, j)], 0.0));
    if n == 0 {
        return G;
    }
    let s = c64::new(0.0, w);
    let Mi = Mat::<c64>::from_fn(n, n, |i, j| {
        let d = if i == j { s } else { c64::new(0.0, 0.0) };
        d - r.A[(i, j)]
    });
    let Bc = Mat::<c64>::from_fn(n, m, |i, j| c64::new(r.B[(i, j)], 0.0));
    let X = Mi.partial_piv_lu().solve(&Bc);
    for y in 0..p {
        for u in 0..m {
            let mut acc = c64::new(0.0, 0.0);
            for k in 0..n {
                acc += X[(k, u)] * r.C[(y, k)];
            }
            G[(y, u)] += acc;
        }
    }
    G
}

fn rigid(sys: &ModalSystem, w: f64) -> Mat<c64> {
    let (p, m) = (sys.n_outputs(), sys.n_inputs());
    let s = c64::new(0.0, w);
    let (i1, i2) = (c64::new(1.0, 0.0) / s, c64::new(1.0, 0.0) / (s * s));
    Mat::<c64>::from_fn(p, m, |y, u| {
        let mut g = c64::new(sys.d[(y, u)], 0.0);
        for k in 0..sys.n_rigid {
            g += (i2 * sys.rigid_cq[(y, k)] + i1 * sys.rigid_cv[(y, k)]) * sys.rigid_b[(k, u)];
        }
        g
    })
}

fn sigma_max(G: &Mat<c64>) -> f64 {
    if G.nrows() == 0 || G.ncols() == 0 {
        return 0.0;
    }
    G.singular_values()
        .map(|v| v.into_iter().fold(0.0, f64::max))
        .unwrap_or(f64::NAN)
}

/// Frequencies (rad/s) of the reduced elastic poles.
fn reduced_pole_freqs(r: &Realization) -> Vec<f64> {
    if r.A.nrows() == 0 {
        return vec![];
    }
    r.A.eigenvalues()
        .map(|v| v.into_iter().map(|l| l.norm()).collect())
        .unwrap_or_default()
}

/// The grid: log spaced, 50 points a decade, from `f_min` to `f_max` Hz, plus
/// every full and reduced mode frequency in range.
pub fn frequency_grid(f_min: f64, f_max: f64, extra_hz: &[f64]) -> Vec<f64> {
    let decades = (f_max / f_min).log10().max(0.0);
    let n = ((decades * 50.0).ceil() as usize).max(2);
    let mut f: Vec<f64> = (0..=n)
        .map(|k| f_min * 10f64.powf(decades * k as f64 / n as f64))
        .collect();
    f.extend(
        extra_hz
            .iter()
            .copied()
            .filter(|x| *x >= f_min && *x <= f_max),
    );
    f.sort_by(|a, b| a.total_cmp(b));
    f.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
    f
}

/// Measure the error of the reduced elastic realization `red` against `sys`
/// on the default grid (0.01 Hz to 10x the highest kept mode), or on
/// `[f_min, f_max]` Hz when given.
pub(crate) fn measure(
    sys: &ModalSystem,
    red: &Realization,
    grid: Option<(f64, f64)>,
) -> Result<MeasuredError> {
    let (p, m) = (sys.n_outputs(), sys.n_inputs());
    let kept_w = reduced_pole_freqs(red);
    let f_top = kept_w.iter().copied().fold(f64::NAN, f64::max).max(0.0) / TWO_PI;
    let f_top = if f_top > 0.0 {
        f_top
    } else {
        sys.omega.first().copied().unwrap_or(TWO_PI) / TWO_PI
    };
    let (f_min, f_max) = grid.unwrap_or((0.01, (10.0 * f_top).max(0.1)));
    let mut extra: Vec<f64> = sys.omega.iter().map(|w| w / TWO_PI).collect();
    extra.extend(kept_w.iter().map(|w| w / TWO_PI));
    let freqs = frequency_grid(f_min, f_max, &extra);
    let full = Full::new(sys)?;
    let mut rel = vec![(f64::NAN, 0.0f64); p * m];
    let mut abs_err = vec![0.0f64; p * m];
    let mut gmax = vec![0.0f64; p * m];
    let mut hinf = (0.0f64, f_min);
    let mut hflex = 0.0f64;
    let mut per_point = Vec::with_capacity(freqs.len());
    for &f in &freqs {
        let w = TWO_PI * f;
        let Gf = full.eval(w, p, m);
        let Gr = eval_realization(red, w);
        let dG = &Gf - &Gr;
        let Gt = &Gf + rigid(sys, w);
        let e = sigma_max(&dG);
        if e > hinf.0 {
            hinf = (e, f);
        }
        hflex = hflex.max(sigma_max(&Gf));
        for y in 0..p {
            for u in 0..m {
                let k = y * m + u;
                gmax[k] = gmax[k].max(Gt[(y, u)].norm());
                abs_err[k] = abs_err[k].max(dG[(y, u)].norm());
            }
        }
        per_point.push((f, dG, Gt));
    }
    for (f, dG, Gt) in &per_point {
        for y in 0..p {
            for u in 0..m {
                let k = y * m + u;
                let g = Gt[(y, u)].norm();
                if gmax[k] > 0.0 && g > 1e-12 * gmax[k] {
                    let r = dG[(y, u)].norm() / g;
                    if rel[k].0.is_nan() || r > rel[k].0 {
                        rel[k] = (r, *f);
                    }
                }
            }
        }
    }
    // static gains of the elastic part
    let dc_full = sys.flex_dc_gain();
    let dc_red = dc_gain(red)?;
    let mut num = 0.0;
    let mut den = 0.0;
    let dc_max = dc_full.amax();
    let mut pairs = Vec::with_capacity(p * m);
    for y in 0..p {
        for u in 0..m {
            let k = y * m + u;
            let d = (dc_full[(y, u)] - dc_red[(y, u)]).abs();
            num += d * d;
            den += dc_full[(y, u)].powi(2);
            pairs.push(PairError {
                input: sys
                    .input_names
                    .get(u)
                    .cloned()
                    .unwrap_or_else(|| format!("u{u}")),
                output: sys
                    .output_names
                    .get(y)
                    .cloned()
                    .unwrap_or_else(|| format!("y{y}")),
                max_relative_error: if rel[k].0.is_nan() {
                    None
                } else {
                    Some(rel[k].0)
                },
                at_hz: rel[k].1,
                max_abs_error: abs_err[k],
                peak_relative_error: if gmax[k] > 0.0 {
                    Some(abs_err[k] / gmax[k])
                } else {
                    None
                },
                dc_gain_error: if dc_full[(y, u)].abs() > 1e-12 * dc_max {
                    Some(d / dc_full[(y, u)].abs())
                } else {
                    None
                },
            });
        }
    }
    Ok(MeasuredError {
        f_min_hz: f_min,
        f_max_hz: f_max,
        n_points: freqs.len(),
        hinf_error: hinf.0,
        hinf_at_hz: hinf.1,
        hinf_flex: hflex,
        dc_gain_error: if den > 0.0 {
            (num / den).sqrt()
        } else {
            num.sqrt()
        },
        pairs,
    })
}

/// `D - C A^-1 B` of a realization (p x m), as nalgebra.
pub(crate) fn dc_gain(r: &Realization) -> Result<nalgebra::DMatrix<f64>> {
    let (p, m) = (r.C.nrows(), r.B.ncols());
    let mut G = nalgebra::DMatrix::from_fn(p, m, |i, j| r.D[(i, j)]);
    if r.A.nrows() == 0 {
        return Ok(G);
    }
    let X = r.A.partial_piv_lu().solve(&r.B);
    let CX = &r.C * &X;
    if !CX.norm_l2().is_finite() {
        return Err(Error::numerical(
            "static gain",
            "the reduced state matrix is singular",
        ));
    }
    for i in 0..p {
        for j in 0..m {
            G[(i, j)] -= CX[(i, j)];
        }
    }
    Ok(G)
}

/// `sigma_max(G(jw))` of the full elastic part at `w` rad/s (tests, benches).
pub(crate) fn flex_response(sys: &ModalSystem, w: f64) -> Result<Mat<c64>> {
    Ok(Full::new(sys)?.eval(w, sys.n_outputs(), sys.n_inputs()))
}

/// Response of a realization at `w` rad/s (tests).
pub(crate) fn realization_response(r: &Realization, w: f64) -> Mat<c64> {
    eval_realization(r, w)
}
