//! Frequency response of a second-order model:
//! `G(jw) = (C_q + jw C_v - w^2 C_a) (K + jw D - w^2 M)^-1 B_u`.

use nalgebra::{Complex, DMatrix};

use super::SecondOrderModel;
use crate::error::{Error, Result};

/// Magnitude and phase of chosen channels on a frequency grid.
#[derive(Debug, Clone)]
pub struct FrequencyResponse {
    /// Frequencies, Hz.
    pub frequencies_hz: Vec<f64>,
    /// `(input, output)` channel names, one per response.
    pub pairs: Vec<(String, String)>,
    /// Complex gain per pair (outer) and frequency (inner), output units per input unit.
    pub gain: Vec<Vec<Complex<f64>>>,
}

impl FrequencyResponse {
    /// Magnitude in dB of pair `k`.
    pub fn magnitude_db(&self, k: usize) -> Vec<f64> {
        self.gain[k]
            .iter()
            .map(|g| 20.0 * g.norm().max(1e-300).log10())
            .collect()
    }

    /// Phase in degrees of pair `k`, unwrapped along the grid.
    pub fn phase_deg(&self, k: usize) -> Vec<f64> {
        let mut out: Vec<f64> = Vec::with_capacity(self.gain[k].len());
        for g in &self.gain[k] {
            let mut p = g.arg().to_degrees();
            if let Some(prev) = out.last() {
                while p - prev > 180.0 {
                    p -= 360.0;
                }
                while p - prev < -180.0 {
                    p += 360.0;
                }
            }
            out.push(p);
        }
        out
    }
}

/// `n` log-spaced frequencies from `f_min` to `f_max` Hz.
pub fn log_grid(f_min: f64, f_max: f64, n: usize) -> Vec<f64> {
    if n < 2 {
        return vec![f_min];
    }
    let (a, b) = (f_min.ln(), f_max.ln());
    (0..n)
        .map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// The response of `pairs` (input index, output index) of `so` at `freqs_hz`.
pub fn frequency_response(
    so: &SecondOrderModel,
    pairs: &[(usize, usize)],
    freqs_hz: &[f64],
) -> Result<FrequencyResponse> {
    let n = so.n_dof();
    for &(i, o) in pairs {
        if i >= so.B_u.ncols() || o >= so.C_q.nrows() {
            return Err(Error::invalid(
                "frequency response",
                format!("channel pair ({i}, {o}) out of range"),
            ));
        }
    }
    let c = |x: f64| Complex::new(x, 0.0);
    let mut gain = vec![Vec::with_capacity(freqs_hz.len()); pairs.len()];
    for &f in freqs_hz {
        if !(f.is_finite() && f > 0.0) {
            return Err(Error::invalid(
                "frequency response",
                format!("frequency {f} Hz must be > 0"),
            ));
        }
        let w = 2.0 * std::f64::consts::PI * f;
        let Z = DMatrix::from_fn(n, n, |i, j| {
            Complex::new(so.K[(i, j)] - w * w * so.M[(i, j)], w * so.D[(i, j)])
        });
        let Bc = so.B_u.map(c);
        let X = Z.lu().solve(&Bc).ok_or_else(|| {
            Error::numerical(
                "frequency response",
                format!("singular at {f} Hz (a mode exactly on the grid)"),
            )
        })?;
        for (k, &(i, o)) in pairs.iter().enumerate() {
            let mut g = Complex::new(0.0, 0.0);
            for d in 0..n {
                let cr = Complex::new(so.C_q[(o, d)] - w * w * so.C_a[(o, d)], w * so.C_v[(o, d)]);
                g += cr * X[(d, i)];
            }
            gain[k].push(g);
        }
    }
    Ok(FrequencyResponse {
        frequencies_hz: freqs_hz.to_vec(),
        pairs: pairs
            .iter()
            .map(|&(i, o)| (so.input_names[i].clone(), so.output_names[o].clone()))
            .collect(),
        gain,
    })
}
