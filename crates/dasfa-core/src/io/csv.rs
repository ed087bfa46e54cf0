//! bode.csv: frequency responses as a table, one row per frequency.
//!
//! Columns: `frequency_hz` (Hz, `%.6e`), then per `(input, output)` pair
//! `INPUT->OUTPUT magnitude_db` (dB, 6 decimals) and
//! `INPUT->OUTPUT phase_deg` (degrees, unwrapped, 4 decimals).

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};
use crate::linear::FrequencyResponse;

/// The header line of bode.csv for `fr` (no newline).
fn header(fr: &FrequencyResponse) -> String {
    let mut csv = String::from("frequency_hz");
    for (i, o) in &fr.pairs {
        let _ = write!(csv, ",{i}->{o} magnitude_db,{i}->{o} phase_deg");
    }
    csv
}

/// bode.csv's text for `fr`.
pub fn bode_csv(fr: &FrequencyResponse) -> String {
    let mut csv = header(fr);
    csv.push('\n');
    let n = fr.pairs.len();
    let mags: Vec<Vec<f64>> = (0..n).map(|k| fr.magnitude_db(k)).collect();
    let phs: Vec<Vec<f64>> = (0..n).map(|k| fr.phase_deg(k)).collect();
    for (j, f) in fr.frequencies_hz.iter().enumerate() {
        let _ = write!(csv, "{f:.6e}");
        for k in 0..n {
            let _ = write!(csv, ",{:.6},{:.4}", mags[k][j], phs[k][j]);
        }
        csv.push('\n');
    }
    csv
}

/// A bode.csv read back: the frequencies (Hz) and per pair its column
/// name stem (`INPUT->OUTPUT`), magnitudes (dB) and phases (degrees).
#[derive(Debug, Clone, PartialEq)]
pub struct BodeTable {
    /// Frequencies, Hz.
    pub frequencies_hz: Vec<f64>,
    /// `INPUT->OUTPUT` per pair.
    pub pairs: Vec<String>,
    /// Magnitude per pair (outer) and frequency (inner), dB.
    pub magnitude_db: Vec<Vec<f64>>,
    /// Phase per pair and frequency, degrees.
    pub phase_deg: Vec<Vec<f64>>,
}

/// Read a bode.csv written by [`bode_csv`]; errors name the file and line.
pub fn read_bode_csv(path: &Path) -> Result<BodeTable> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text.lines();
    let head = lines
        .next()
        .ok_or_else(|| Error::parse(path, "line 1", "empty; expected a header"))?;
    let cols: Vec<&str> = head.split(',').collect();
    if cols.first() != Some(&"frequency_hz") || cols.len() % 2 != 1 {
        return Err(Error::parse(
            path,
            "line 1",
            "expected `frequency_hz` then magnitude_db / phase_deg column pairs",
        ));
    }
    let pairs: Vec<String> = cols[1..]
        .chunks(2)
        .map(|c| c[0].trim_end_matches(" magnitude_db").to_string())
        .collect();
    let mut t = BodeTable {
        frequencies_hz: vec![],
        magnitude_db: vec![vec![]; pairs.len()],
        phase_deg: vec![vec![]; pairs.len()],
        pairs,
    };
    for (n, line) in lines.enumerate() {
        let vals: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| Error::parse(path, format!("line {}", n + 2), e.to_string()))?;
        if vals.len() != cols.len() {
            return Err(Error::parse(
                path,
                format!("line {}", n + 2),
                format!("{} values, expected {}", vals.len(), cols.len()),
            ));
        }
        t.frequencies_hz.push(vals[0]);
        for k in 0..t.pairs.len() {
            t.magnitude_db[k].push(vals[1 + 2 * k]);
            t.phase_deg[k].push(vals[2 + 2 * k]);
        }
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Complex;

    /// A gain of 10 at -90 degrees is 20 dB, -90 deg; the table reads back.
    #[test]
    fn bode_csv_round_trip() {
        let fr = FrequencyResponse {
            frequencies_hz: vec![0.1, 1.0],
            pairs: vec![("torque_z".into(), "attitude_z".into())],
            gain: vec![vec![Complex::new(0.0, -10.0), Complex::new(1.0, 0.0)]],
        };
        let text = bode_csv(&fr);
        assert!(text.starts_with(
            "frequency_hz,torque_z->attitude_z magnitude_db,torque_z->attitude_z phase_deg\n"
        ));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bode.csv");
        std::fs::write(&p, &text).unwrap();
        let t = read_bode_csv(&p).unwrap();
        assert_eq!(t.pairs, ["torque_z->attitude_z"]);
        assert_eq!(t.frequencies_hz, [0.1, 1.0]);
        assert!((t.magnitude_db[0][0] - 20.0).abs() < 1e-6);
        assert!((t.phase_deg[0][0] + 90.0).abs() < 1e-4);
        assert!(t.magnitude_db[0][1].abs() < 1e-6);
        std::fs::write(&p, text + "1.0,2.0\n").unwrap();
        let e = read_bode_csv(&p).unwrap_err().to_string();
        assert!(
            e.contains("line 4") && e.contains("2 values, expected 3"),
            "{e}"
        );
    }
}
