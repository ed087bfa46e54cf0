//! OUTPUT2 (.op2) reader (docs/nastran.md section g): Fortran sequential records,
//! little- or big-endian, 32- or 64-bit words. Reads LAMA, OUGV1 / OUG1 /
//! BOUGV1 / OPHIG / BOPHIG eigenvectors, OGPWG, PVT0 (WTMASS, GRDPNT), GEOM1
//! (GRID, CORD2x, CORD1x) and GEOM2 (CONM2); every other table is skipped
//! record by record (one streaming pass, memory bounded by the largest record).

use std::collections::HashMap;
use std::io::{BufReader, Read};
use std::path::Path;

use nalgebra::Matrix6;

use super::bdf::{Conm2, Deck};
use super::coord::{CoordCard, CoordDef, CoordKind, GridCard};
use super::lines::{read_exact_or_eof, Progress};
use super::results::{
    push_vector, EigenvalueRow, Eigenvector, Format, GridPointWeight, NastranResults, Op2Matrix,
    ParticipationTable, PointKind,
};
use crate::error::{Error, Result};

mod geom;
mod matrix;

use self::geom::{geom1, geom2, geom4, pvt0};
use self::matrix::{matrix_of, matrix_string, meffmass, MEFF_MATRICES};

struct Op2<'p> {
    r: BufReader<std::fs::File>,
    le: bool,
    /// Word size in bytes (4 or 8).
    w: usize,
    pos: u64,
    total: u64,
    last_report: u64,
    progress: Option<Progress<'p>>,
    path: std::path::PathBuf,
    nrec: u64,
}

impl Op2<'_> {
    fn err(&self, msg: impl Into<String>) -> Error {
        Error::parse(
            &self.path,
            format!("record {} (byte {})", self.nrec, self.pos),
            msg,
        )
    }

    fn u32_of(&self, b: [u8; 4]) -> u32 {
        u32::from_le_bytes(self.to_le(b))
    }

    /// `N` bytes in little-endian order (reversed in a big-endian file).
    fn to_le<const N: usize>(&self, mut a: [u8; N]) -> [u8; N] {
        if !self.le {
            a.reverse();
        }
        a
    }

    /// The `N` bytes at byte offset `at` of `b`, little-endian.
    fn bytes<const N: usize>(&self, b: &[u8], at: usize) -> Option<[u8; N]> {
        Some(self.to_le(b.get(at..at + N)?.try_into().ok()?))
    }

    /// Read one Fortran record into `buf`; `false` at a clean end of file.
    fn record(&mut self, buf: &mut Vec<u8>) -> Result<bool> {
        let mut l = [0u8; 4];
        let ok = read_exact_or_eof(&mut self.r, &mut l).map_err(|e| Error::io(&self.path, e))?;
        if !ok {
            return Ok(false);
        }
        let n = self.u32_of(l) as usize;
        if n as u64 > self.total.saturating_sub(self.pos) {
            return Err(self.err(format!(
                "record length {n} runs past the end of the file (truncated or not an op2)"
            )));
        }
        buf.resize(n, 0);
        self.r
            .read_exact(buf)
            .map_err(|_| self.err("file ends inside a record (truncated)"))?;
        let mut l2 = [0u8; 4];
        self.r
            .read_exact(&mut l2)
            .map_err(|_| self.err("file ends inside a record (truncated)"))?;
        if l2 != l {
            return Err(self.err(format!(
                "record length words differ ({} then {})",
                n,
                self.u32_of(l2)
            )));
        }
        self.pos += n as u64 + 8;
        self.nrec += 1;
        if self.pos - self.last_report > (16 << 20) {
            self.last_report = self.pos;
            if let Some(p) = self.progress.as_mut() {
                p(self.pos, self.total);
            }
        }
        Ok(true)
    }

    /// Word `i` as an integer (int32 or int64 by word size).
    fn int(&self, b: &[u8], i: usize) -> Option<i64> {
        Some(if self.w == 4 {
            i64::from(i32::from_le_bytes(self.bytes(b, 4 * i)?))
        } else {
            i64::from_le_bytes(self.bytes(b, 8 * i)?)
        })
    }

    /// Word `i` as a real (float32 or float64 by word size).
    fn real(&self, b: &[u8], i: usize) -> Option<f64> {
        Some(if self.w == 4 {
            f64::from(self.real32(b, i)?)
        } else {
            self.real64_at(b, 8 * i)?
        })
    }

    /// Word `i` as float32 (32-bit files).
    fn real32(&self, b: &[u8], i: usize) -> Option<f32> {
        Some(f32::from_le_bytes(self.bytes(b, 4 * i)?))
    }

    /// A float64 at byte offset `byte` (also two 4-byte words of a 32-bit file, NX GRID record).
    fn real64_at(&self, b: &[u8], byte: usize) -> Option<f64> {
        Some(f64::from_le_bytes(self.bytes(b, byte)?))
    }

    fn marker(&mut self, buf: &mut Vec<u8>) -> Result<i64> {
        if !self.record(buf)? {
            return Err(self.err("file ends where a marker was expected (truncated)"));
        }
        if buf.len() != self.w {
            return Err(self.err(format!(
                "expected a {}-byte marker record, found {} bytes",
                self.w,
                buf.len()
            )));
        }
        self.int(buf, 0).ok_or_else(|| self.err("bad marker"))
    }

    fn words(&self, b: &[u8]) -> usize {
        b.len() / self.w
    }
}

fn name_of(b: &[u8]) -> String {
    let s: Vec<u8> = if b.len() >= 16
        && b[4..8].iter().all(|c| *c == b' ')
        && b[8..12].iter().any(|c| *c != b' ')
    {
        [&b[0..4], &b[8..12]].concat()
    } else {
        b.iter().take(8).copied().collect()
    };
    String::from_utf8_lossy(&s)
        .trim()
        .trim_end_matches('\0')
        .trim()
        .to_string()
}

const OUG_NAMES: [&str; 6] = ["OUGV1", "OUG1", "BOUGV1", "OPHIG", "BOPHIG", "OUGV2"];

/// Read an op2 file.
pub fn read_op2(path: &Path, progress: Option<Progress<'_>>) -> Result<NastranResults> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let total = f.metadata().map(|m| m.len()).unwrap_or(0);
    let mut r = BufReader::with_capacity(1 << 20, f);
    let mut first = [0u8; 4];
    if !read_exact_or_eof(&mut r, &mut first).map_err(|e| Error::io(path, e))? {
        return Err(Error::parse(path, "byte 0", "empty file"));
    }
    let le_v = u32::from_le_bytes(first);
    let be_v = u32::from_be_bytes(first);
    let (le, w) = match (le_v, be_v) {
        (4, _) | (8, _) => (true, le_v as usize),
        (_, 4) | (_, 8) => (false, be_v as usize),
        _ => {
            return Err(Error::parse(
                path,
                "byte 0",
                "not an OUTPUT2 file: the first word is not a 4- or 8-byte record length (write it with PARAM,POST,-1 or -2)",
            ))
        }
    };
    // Re-open to read from byte 0 with the record reader.
    drop(r);
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut op = Op2 {
        r: BufReader::with_capacity(1 << 20, f),
        le,
        w,
        pos: 0,
        total,
        last_report: 0,
        progress,
        path: path.to_path_buf(),
        nrec: 0,
    };
    let mut res = NastranResults::new(path.to_path_buf(), Format::Op2);
    if w == 8 {
        res.notes.push("64-bit op2".into());
    }
    if !le {
        res.notes.push("big-endian op2".into());
    }
    let mut geo = Deck {
        path: path.to_path_buf(),
        ..Default::default()
    };
    let mut have_geo = false;
    let mut buf = Vec::new();
    let mut aux = Vec::new();
    // Optional file header: [3] date [7] 'NASTRAN FORT TAPE ID CODE - ' [2] label [-1] [0].
    let m = op.marker(&mut buf)?;
    let mut pending_name: Option<Vec<u8>> = None;
    if m == 3 {
        op.record(&mut buf)?;
        if let (Some(mo), Some(d), Some(y)) = (op.int(&buf, 0), op.int(&buf, 1), op.int(&buf, 2)) {
            let y = if y < 100 { 2000 + y } else { 1900 + y };
            res.date = Some(format!("{y:04}-{mo:02}-{d:02}"));
        }
        let _ = op.marker(&mut buf)?; // 7
        op.record(&mut buf)?;
        let _ = op.marker(&mut buf)?; // 2
        op.record(&mut buf)?;
        let label = String::from_utf8_lossy(&buf)
            .split_whitespace()
            .collect::<Vec<_>>()
            .join("");
        res.solver = Some(match label.as_str() {
            "XXXXXXXX" => "MSC Nastran".to_string(),
            l if l.starts_with("NX") => format!("NX/Simcenter Nastran {}", &l[2..]),
            l => l.to_string(),
        });
        let _ = op.marker(&mut buf)?; // -1
        let _ = op.marker(&mut buf)?; // 0
    } else if m == 2 {
        let mut nb = Vec::new();
        op.record(&mut nb)?;
        pending_name = Some(nb);
    } else {
        return Err(op.err(format!(
            "expected the file header marker 3 or a table-name marker 2, found {m}"
        )));
    }
    loop {
        let name_bytes = match pending_name.take() {
            Some(n) => n,
            None => {
                if !op.record(&mut buf)? {
                    break; // end of file after the last table
                }
                if buf.len() != w {
                    return Err(op.err("expected a table-name marker"));
                }
                let m = op.int(&buf, 0).unwrap_or(0);
                if m == 0 {
                    break;
                }
                let mut nb = Vec::new();
                if !op.record(&mut nb)? {
                    return Err(op.err("file ends after a table-name marker (truncated)"));
                }
                nb
            }
        };
        let name = name_of(&name_bytes);
        res.saw(&name);
        let _ = op.marker(&mut buf)?; // -1
        let _ = op.marker(&mut buf)?; // 7
        op.record(&mut aux)?; // trailer
        let trailer = aux.clone();
        let _ = op.marker(&mut buf)?; // -2
        let kind = if MEFF_MATRICES.contains(&name.as_str()) {
            8
        } else if name == "LAMA" {
            1
        } else if OUG_NAMES.contains(&name.as_str()) {
            2
        } else if name == "OGPWG" {
            3
        } else if name.starts_with("GEOM1") {
            4
        } else if name.starts_with("GEOM2") {
            5
        } else if name.starts_with("GEOM4") {
            7
        } else if name == "PVT0" {
            6
        } else {
            0
        };
        if name.starts_with("BOUGV1") || name.starts_with("BOPHIG") || name == "OPHIG" {
            res.vectors_in_basic = true;
        }
        let mut s = 0usize; // subtable number (0 = the subtable-name record)
        let mut header: Vec<u8> = Vec::new();
        let mut matrix = if kind == 8 {
            Some(matrix_of(&op, &name, &trailer)?)
        } else {
            None
        };
        loop {
            let _one = op.marker(&mut buf)?;
            let _zero = op.marker(&mut buf)?;
            let n = op.marker(&mut buf)?;
            if n == 0 {
                break;
            }
            if n < 0 {
                // An empty subtable (a matrix column without strings): `n` is the next index marker.
                s += 1;
                continue;
            }
            // The logical record, possibly split into several Fortran records.
            let mut data = Vec::new();
            let next = loop {
                op.record(&mut aux)?;
                if let (Some(m), true) = (matrix.as_mut(), s > 0) {
                    // each record of a matrix column is one string
                    matrix_string(&op, m, s - 1, &aux)?;
                } else if kind != 0 || s == 0 {
                    data.extend_from_slice(&aux);
                }
                let m = op.marker(&mut buf)?;
                if m <= 0 {
                    break m;
                }
            };
            let _ = next;
            match kind {
                1..=3 if s % 2 == 1 => header = std::mem::take(&mut data),
                1 if s > 0 => lama(&op, &header, &data, &mut res)?,
                2 if s > 0 => oug(&op, &name, &header, &data, &mut res)?,
                3 if s > 0 => ogpwg(&op, &header, &data, &mut res)?,
                4 if s > 0 => {
                    have_geo = true;
                    geom1(&op, &data, &mut geo)?
                }
                5 if s > 0 => {
                    have_geo = true;
                    geom2(&op, &data, &mut geo)?
                }
                6 => pvt0(&op, &data, &mut geo),
                7 if s > 0 => geom4(&op, &data, &mut geo),
                _ => {}
            }
            s += 1;
        }
        if let Some((m, _)) = matrix {
            res.matrices.push(m);
        }
    }
    if let Some(p) = op.progress.as_mut() {
        p(total, total);
    }
    meffmass(&mut res)?;
    if have_geo || !geo.params.is_empty() {
        res.geometry = Some(geo);
    }
    Ok(res)
}

fn lama(op: &Op2, h: &[u8], d: &[u8], res: &mut NastranResults) -> Result<()> {
    let nw = op.int(h, 9).unwrap_or(7).max(7) as usize;
    let sub = op.int(h, 3).unwrap_or(1);
    let _ = sub;
    let n = op.words(d) / nw;
    let sc = res.subcase_mut(1);
    for k in 0..n {
        let b = k * nw;
        let (Some(mode), Some(order)) = (op.int(d, b), op.int(d, b + 1)) else {
            break;
        };
        let g = |i| op.real(d, b + i).unwrap_or(f64::NAN);
        sc.eigenvalues.push(EigenvalueRow {
            mode: u32::try_from(mode).map_err(|_| op.err(format!("LAMA: mode number {mode}")))?,
            order: u32::try_from(order).unwrap_or(0),
            eigenvalue: g(2),
            radians: g(3),
            cycles: g(4),
            generalized_mass: g(5),
            generalized_stiffness: g(6),
        });
    }
    Ok(())
}

fn oug(op: &Op2, name: &str, h: &[u8], d: &[u8], res: &mut NastranResults) -> Result<()> {
    if op.words(h) < 10 {
        return Err(op.err(format!(
            "{name}: header record has {} words, expected 146",
            op.words(h)
        )));
    }
    let approach = op.int(h, 0).unwrap_or(0);
    let table = op.int(h, 1).unwrap_or(0) % 1000;
    if approach / 10 != 2 || table != 7 {
        return Ok(()); // not a real eigenvector (static, transient, ...)
    }
    let subcase = u32::try_from(op.int(h, 3).unwrap_or(1)).unwrap_or(1);
    let mode = op.int(h, 4).unwrap_or(0);
    let mode = u32::try_from(mode).map_err(|_| op.err(format!("{name}: mode number {mode}")))?;
    let eig = op.real(h, 5);
    let fmt = op.int(h, 8).unwrap_or(1);
    let nw = op.int(h, 9).unwrap_or(8);
    if fmt != 1 || nw != 8 {
        return Err(op.err(format!(
            "{name}: format code {fmt}, {nw} words per point; expected real output (1, 8)"
        )));
    }
    let n = op.words(d) / 8;
    if !op.words(d).is_multiple_of(8) {
        return Err(op.err(format!(
            "{name}: data record of {} words is not a multiple of 8",
            op.words(d)
        )));
    }
    let mut v = Eigenvector {
        mode,
        eigenvalue: eig,
        ..Default::default()
    };
    v.ids.reserve(n);
    if op.w == 4 {
        v.values32.reserve(n);
    } else {
        v.values.reserve(n);
    }
    v.kinds.reserve(n);
    let point = |idf: i64, t: i64| -> Result<(u32, PointKind)> {
        let id =
            u32::try_from(idf / 10).map_err(|_| op.err(format!("{name}: point field {idf}")))?;
        let kind = match t {
            1 => PointKind::Grid,
            2 => PointKind::Scalar,
            t => PointKind::Other(u8::try_from(t).unwrap_or(255)),
        };
        Ok((id, kind))
    };
    if op.w == 4 {
        // 32 bytes per point: two int32 and six float32, kept as float32
        for c in d.chunks_exact(32) {
            let word = |i: usize| op.to_le([c[4 * i], c[4 * i + 1], c[4 * i + 2], c[4 * i + 3]]);
            let (id, kind) = point(
                i64::from(i32::from_le_bytes(word(0))),
                i64::from(i32::from_le_bytes(word(1))),
            )?;
            let x = |i: usize| f32::from_le_bytes(word(i));
            v.values32.push([x(2), x(3), x(4), x(5), x(6), x(7)]);
            v.ids.push(id);
            v.kinds.push(kind);
        }
    } else {
        for k in 0..n {
            let b = k * 8;
            let (id, kind) = point(op.int(d, b).unwrap_or(0), op.int(d, b + 1).unwrap_or(0))?;
            let x = |i: usize| op.real(d, b + i).unwrap_or(f64::NAN);
            v.values.push([x(2), x(3), x(4), x(5), x(6), x(7)]);
            v.ids.push(id);
            v.kinds.push(kind);
        }
    }
    push_vector(res.subcase_mut(subcase), v);
    Ok(())
}

fn ogpwg(op: &Op2, h: &[u8], d: &[u8], res: &mut NastranResults) -> Result<()> {
    if op.words(d) < 36 {
        return Err(op.err(format!(
            "OGPWG data record has {} words, expected 78",
            op.words(d)
        )));
    }
    let reference = op.int(h, 2).unwrap_or(0);
    let mo = Matrix6::from_fn(|i, j| op.real(d, 6 * i + j).unwrap_or(f64::NAN));
    res.gpwg = Some(GridPointWeight {
        reference_grid: u32::try_from(reference).unwrap_or(0),
        mo,
        wtmass_applied: false,
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal op2 (header, LAMA, OUGV1 with 2 grids x 2 modes) in any
    /// byte order and word size, written the way docs/nastran.md section g describes.
    #[allow(clippy::vec_init_then_push)]
    fn synth(le: bool, w: usize) -> Vec<u8> {
        let mut out = Vec::new();
        let len = |n: usize| {
            if le {
                (n as u32).to_le_bytes()
            } else {
                (n as u32).to_be_bytes()
            }
        };
        let int = |v: i64| -> Vec<u8> {
            match (w, le) {
                (4, true) => (v as i32).to_le_bytes().to_vec(),
                (4, false) => (v as i32).to_be_bytes().to_vec(),
                (_, true) => v.to_le_bytes().to_vec(),
                (_, false) => v.to_be_bytes().to_vec(),
            }
        };
        let real = |v: f64| -> Vec<u8> {
            match (w, le) {
                (4, true) => (v as f32).to_le_bytes().to_vec(),
                (4, false) => (v as f32).to_be_bytes().to_vec(),
                (_, true) => v.to_le_bytes().to_vec(),
                (_, false) => v.to_be_bytes().to_vec(),
            }
        };
        let mut rec = |b: &[u8]| {
            out.extend_from_slice(&len(b.len()));
            out.extend_from_slice(b);
            out.extend_from_slice(&len(b.len()));
        };
        let name = |s: &str| -> Vec<u8> {
            let mut b = format!("{s:<8}").into_bytes();
            if w == 8 {
                b.extend_from_slice(b"        ");
            }
            b
        };
        let header = |approach: i64, table: i64, mode: i64, eig: f64, nw: i64| -> Vec<u8> {
            let mut h = Vec::new();
            for i in 0..146 {
                h.extend(match i {
                    0 => int(approach),
                    1 => int(table),
                    3 => int(1),
                    4 => int(mode),
                    5 => real(eig),
                    8 => int(1),
                    9 => int(nw),
                    _ => int(0),
                });
            }
            h
        };
        let mut recs: Vec<Vec<u8>> = Vec::new();
        recs.push(int(3));
        recs.push([int(12), int(12), int(26)].concat());
        recs.push(int(7));
        recs.push(b"NASTRAN FORT TAPE ID CODE - ".to_vec());
        recs.push(int(2));
        recs.push(b"XXXXXXXX".to_vec());
        recs.push(int(-1));
        recs.push(int(0));
        let table = |recs: &mut Vec<Vec<u8>>, n: &str, parts: Vec<Vec<u8>>| {
            recs.push(int(2));
            recs.push(name(n));
            recs.push(int(-1));
            recs.push(int(7));
            recs.push((0..7).flat_map(|_| int(0)).collect());
            recs.push(int(-2));
            recs.push(int(1));
            recs.push(int(0));
            let sub = name(n);
            recs.push(int((sub.len() / w) as i64));
            recs.push(sub);
            let mut k = -3;
            for p in parts {
                recs.push(int(k));
                recs.push(int(1));
                recs.push(int(0));
                recs.push(int((p.len() / w) as i64));
                recs.push(p);
                k -= 1;
            }
            recs.push(int(k));
            recs.push(int(1));
            recs.push(int(0));
            recs.push(int(0));
        };
        let eig = [39.478416, 631.65466];
        let lama: Vec<u8> = (0..2)
            .flat_map(|k| {
                let l = eig[k];
                [
                    int(k as i64 + 1),
                    int(k as i64 + 1),
                    real(l),
                    real(l.sqrt()),
                    real(l.sqrt() / std::f64::consts::TAU),
                    real(1.0),
                    real(l),
                ]
                .concat()
            })
            .collect();
        table(&mut recs, "LAMA", vec![header(21, 6, 0, 0.0, 7), lama]);
        let mut parts = Vec::new();
        for k in 0..2 {
            parts.push(header(21, 7, k + 1, eig[k as usize], 8));
            let mut d = Vec::new();
            for g in 1..=2i64 {
                d.extend(int(g * 10 + 1));
                d.extend(int(1));
                for c in 0..6 {
                    d.extend(real((k * 100 + g * 10 + c) as f64 * 0.5));
                }
            }
            parts.push(d);
        }
        table(&mut recs, "OUGV1", parts);
        recs.push(int(0));
        for r in recs {
            rec(&r);
        }
        out
    }

    #[test]
    fn both_byte_orders_and_word_sizes() {
        let dir = tempfile::tempdir().unwrap();
        for (le, w) in [(true, 4), (false, 4), (true, 8), (false, 8)] {
            let p = dir.path().join(format!("s_{le}_{w}.op2"));
            std::fs::write(&p, synth(le, w)).unwrap();
            let r = read_op2(&p, None).unwrap_or_else(|e| panic!("le={le} w={w}: {e}"));
            let sc = &r.subcases[0];
            assert_eq!(sc.eigenvalues.len(), 2, "le={le} w={w}");
            assert!((sc.eigenvalues[1].eigenvalue - 631.65466).abs() < 1e-3);
            assert_eq!(sc.vectors.len(), 2);
            assert_eq!(sc.vectors[1].ids, vec![1, 2]);
            // mode 2, grid 2, component R3: (1*100 + 2*10 + 5) * 0.5
            assert_eq!(sc.vectors[1].value(1)[5], 62.5, "le={le} w={w}");
            assert_eq!(r.tables, vec!["LAMA".to_string(), "OUGV1".to_string()]);
        }
    }
}
