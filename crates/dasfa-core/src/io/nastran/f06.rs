//! f06 print-file reader (docs/nastran.md sections 0, a-d): REAL EIGENVALUES,
//! REAL EIGENVECTOR blocks (MSC/NX layout and MYSTRAN's), GRID POINT WEIGHT
//! GENERATOR, MODAL PARTICIPATION FACTORS. One streaming pass, line by line.

use std::path::Path;

use nalgebra::Matrix6;

use super::lines::{find, Lines, Progress};
use super::num::{cols, parse_fixed_real, parse_fixed_uint, parse_int, parse_real, tokens, trim};
use super::results::{
    push_vector, EigenvalueRow, Eigenvector, Format, GridPointWeight, NastranResults,
    ParticipationTable, PointKind,
};
use crate::error::{Error, Result};

enum State {
    Idle,
    Eig {
        fresh: bool,
    },
    Vector(Eigenvector),
    Gpwg {
        reference: u32,
        rows: Vec<[f64; 6]>,
        budget: usize,
    },
    Part(ParticipationTable),
}

const EIG_TITLE: &[u8] = b"R E A L   E I G E N V A L U E S";
const VEC_TITLE: &[u8] = b"R E A L   E I G E N V E C T O R   N O .";
const MYS_VEC: &[u8] = b"OUTPUT FOR EIGENVECTOR";
const GPWG_TITLE: &[u8] = b"W E I G H T   G E N E R A T O R";
const PART_SPACED: &[u8] = b"M O D A L   P A R T I C I P A T I O N   F A C T O R S";
const PART_PLAIN: &[u8] = b"MODAL PARTICIPATION FACTORS";

struct F06<'a> {
    res: NastranResults,
    subcase: u32,
    header_left: u8,
    last_eigenvalue: Option<f64>,
    path: &'a Path,
}

/// Read an f06 file.
pub fn read_f06(path: &Path, progress: Option<Progress<'_>>) -> Result<NastranResults> {
    let mut lines = Lines::open(path, progress)?;
    let mut p = F06 {
        res: NastranResults::new(path.to_path_buf(), Format::F06),
        subcase: 1,
        header_left: 0,
        last_eigenvalue: None,
        path,
    };
    let mut state = State::Idle;
    while let Some((ln, line)) = lines.next_line()? {
        // Fast path: a data row of the current eigenvector block (no move of the state).
        if let State::Vector(v) = &mut state {
            if p.vector_row(line, ln, v)? {
                continue;
            }
        }
        state = p.line(line, ln, state)?;
    }
    p.finish(state);
    Ok(p.res)
}

fn is_blank(l: &[u8]) -> bool {
    trim(l).is_empty()
}

fn has_letters(l: &[u8]) -> bool {
    l.iter().any(|c| c.is_ascii_alphabetic())
}

impl F06<'_> {
    fn err(&self, ln: usize, msg: impl Into<String>) -> Error {
        Error::parse(self.path, format!("line {ln}"), msg)
    }

    fn finish(&mut self, state: State) {
        match state {
            State::Vector(v) if !v.ids.is_empty() => {
                let sc = self.subcase;
                push_vector(self.res.subcase_mut(sc), v);
            }
            State::Gpwg {
                reference, rows, ..
            } if rows.len() == 6 => {
                self.res.gpwg = Some(GridPointWeight {
                    reference_grid: reference,
                    mo: Matrix6::from_fn(|i, j| rows[i][j]),
                    wtmass_applied: false,
                });
            }
            State::Part(t) if !t.modes.is_empty() => {
                let sc = self.subcase;
                self.res.subcase_mut(sc).participation = Some(t);
            }
            _ => {}
        }
    }

    fn line(&mut self, line: &[u8], ln: usize, state: State) -> Result<State> {
        // (The caller has tried `vector_row` on the line when in a vector block.)
        // Page header: `1` in column 1, then subtitle and label lines.
        if line.first() == Some(&b'1') && find(line, b"PAGE").is_some() {
            self.page_header(line);
            self.header_left = 2;
            self.last_eigenvalue = None;
            return Ok(match state {
                State::Vector(_) => {
                    self.finish(state);
                    State::Idle
                }
                s => s,
            });
        }
        if self.header_left > 0 {
            self.header_left -= 1;
            self.subcase_from(line);
            return Ok(state);
        }
        if let Some(s) = self.anchor(line, ln, &state)? {
            self.finish(state);
            return Ok(s);
        }
        match state {
            State::Idle => {
                if let Some(i) = find(line, b"EIGENVALUE =") {
                    if find(line, b"TRIAL").is_none() {
                        self.last_eigenvalue = parse_real(cols(line, i + 12, i + 28));
                    }
                } else if find(line, b"MYSTRAN Version").is_some() && self.res.solver.is_none() {
                    let t = String::from_utf8_lossy(trim(line)).to_string();
                    let end = t.find("MYSTRAN developed").unwrap_or(t.len());
                    self.res.solver = Some(t[..end].trim().to_string());
                }
                Ok(State::Idle)
            }
            State::Eig { fresh } => {
                if let Some(row) = eig_row(line) {
                    let sc = self.subcase;
                    let t = &mut self.res.subcase_mut(sc).eigenvalues;
                    if fresh && !t.is_empty() && t.iter().any(|r| r.mode == row.mode) {
                        // A second table for the same subcase (residual-vector
                        // augmentation): the later one replaces the first.
                        t.clear();
                        self.res.notes.push(format!(
                            "line {ln}: a second REAL EIGENVALUES table replaces the first"
                        ));
                    }
                    let t = &mut self.res.subcase_mut(sc).eigenvalues;
                    if let Some(prev) = t.last().map(|r| r.mode) {
                        if row.mode <= prev {
                            return Err(self.err(
                                ln,
                                format!("eigenvalue table: mode {} after mode {prev}", row.mode),
                            ));
                        }
                    }
                    self.res.subcase_mut(sc).eigenvalues.push(row);
                    return Ok(State::Eig { fresh: false });
                }
                if is_blank(line) || is_eig_header(line) {
                    return Ok(State::Eig { fresh });
                }
                Ok(State::Idle)
            }
            State::Vector(v) => {
                if v.ids.is_empty()
                    || is_blank(line)
                    || find(line, b"POINT ID.").is_some()
                    || find(line, b"GRID     COORD").is_some()
                    || trim(line) == b"SYS"
                {
                    return Ok(State::Vector(v));
                }
                let sc = self.subcase;
                if !v.ids.is_empty() {
                    push_vector(self.res.subcase_mut(sc), v);
                }
                Ok(State::Idle)
            }
            State::Gpwg {
                reference,
                mut rows,
                budget,
            } => {
                let mut reference = reference;
                let up = line.to_ascii_uppercase();
                if find(&up, b"REFERENCE POINT").is_some() {
                    if let Some(r) = tokens(&up)
                        .filter_map(|t| parse_int(t.strip_suffix(b")").unwrap_or(t)))
                        .last()
                    {
                        reference = u32::try_from(r).map_err(|_| {
                            self.err(ln, format!("GPWG reference point {r} is not a grid id"))
                        })?;
                    }
                } else if line.contains(&b'*') && rows.len() < 6 {
                    let nums: Vec<&[u8]> = line
                        .split(|c| *c == b'*' || *c == b' ')
                        .filter(|t| !t.is_empty())
                        .collect();
                    if nums.len() == 6 {
                        let mut row = [0.0; 6];
                        for (k, t) in nums.iter().enumerate() {
                            row[k] = parse_real(t).filter(|x| x.is_finite()).ok_or_else(|| {
                                self.err(
                                    ln,
                                    format!(
                                        "GPWG rigid mass matrix: `{}` is not a number",
                                        String::from_utf8_lossy(t)
                                    ),
                                )
                            })?;
                        }
                        rows.push(row);
                    }
                }
                if rows.len() == 6 {
                    self.res.gpwg = Some(GridPointWeight {
                        reference_grid: reference,
                        mo: Matrix6::from_fn(|i, j| rows[i][j]),
                        wtmass_applied: false,
                    });
                    return Ok(State::Idle);
                }
                if budget == 0 {
                    return Err(self.err(
                        ln,
                        "GRID POINT WEIGHT GENERATOR output without a 6x6 rigid mass matrix (MO)",
                    ));
                }
                Ok(State::Gpwg {
                    reference,
                    rows,
                    budget: budget - 1,
                })
            }
            State::Part(mut t) => {
                let up = line.to_ascii_uppercase();
                if find(&up, b"REFERENCE POINT").is_some() {
                    t.reference_grid = tokens(&up)
                        .filter_map(parse_int)
                        .last()
                        .and_then(|r| u32::try_from(r).ok());
                    return Ok(State::Part(t));
                }
                let toks: Vec<&[u8]> = tokens(line).collect();
                if toks.len() == 8 {
                    if let Some(mode) = parse_int(toks[0]) {
                        let mut row = [0.0; 6];
                        for k in 0..6 {
                            row[k] = parse_real(toks[k + 2])
                                .filter(|x| x.is_finite())
                                .ok_or_else(|| {
                                    self.err(
                                        ln,
                                        format!(
                                            "participation factor `{}` is not a number",
                                            String::from_utf8_lossy(toks[k + 2])
                                        ),
                                    )
                                })?;
                        }
                        let mode = u32::try_from(mode)
                            .map_err(|_| self.err(ln, "negative mode number"))?;
                        t.modes.push(mode);
                        t.factors.push(row);
                        return Ok(State::Part(t));
                    }
                }
                if is_blank(line)
                    || !has_letters(line) && !line.contains(&b'-')
                    || is_part_header(&up)
                {
                    return Ok(State::Part(t));
                }
                self.finish(State::Part(t));
                Ok(State::Idle)
            }
        }
    }

    fn page_header(&mut self, line: &[u8]) {
        if self.res.solver.is_none() {
            let up = line.to_ascii_uppercase();
            if let Some(i) = find(&up, b"NASTRAN") {
                // back up over the vendor word (MSC, MSC., NX, Simcenter)
                let start = line[..i]
                    .iter()
                    .rposition(|c| *c == b' ')
                    .map_or(0, |k| k + 1);
                let start = if start == i && i > 0 {
                    line[..i - 1]
                        .iter()
                        .rposition(|c| *c == b' ')
                        .map_or(0, |k| k + 1)
                } else {
                    start
                };
                let end = find(line, b"PAGE").unwrap_or(line.len());
                self.res.solver =
                    Some(String::from_utf8_lossy(trim(&line[start..end])).to_string());
                // the date: the text before the solver, after the title
                let pre = String::from_utf8_lossy(line.get(1..start).unwrap_or(&[])).to_string();
                let words: Vec<&str> = pre.split_whitespace().collect();
                if words.len() >= 3 {
                    self.res.date = Some(words[words.len() - 3..].join(" "));
                }
            }
        }
    }

    fn subcase_from(&mut self, line: &[u8]) {
        if let Some(i) = find(line, b"SUBCASE") {
            if let Some(v) = tokens(&line[i + 7..]).next().and_then(parse_int) {
                if let Ok(v) = u32::try_from(v) {
                    self.subcase = v;
                }
            }
        }
    }

    fn anchor(&mut self, line: &[u8], ln: usize, state: &State) -> Result<Option<State>> {
        if !line.contains(&b' ') {
            return Ok(None);
        }
        if find(line, EIG_TITLE).is_some() {
            self.res.saw("REAL EIGENVALUES");
            let fresh = !matches!(state, State::Eig { .. });
            return Ok(Some(State::Eig { fresh }));
        }
        if let Some(i) = find(line, VEC_TITLE) {
            self.res.saw("REAL EIGENVECTOR");
            let mode = tokens(&line[i + VEC_TITLE.len()..])
                .next()
                .and_then(parse_int);
            let mode = mode
                .and_then(|m| u32::try_from(m).ok())
                .ok_or_else(|| self.err(ln, "REAL EIGENVECTOR NO. without a mode number"))?;
            return Ok(Some(State::Vector(Eigenvector {
                mode,
                eigenvalue: self.last_eigenvalue,
                ..Default::default()
            })));
        }
        if let Some(i) = find(line, MYS_VEC) {
            self.res.saw("REAL EIGENVECTOR");
            let mode = tokens(&line[i + MYS_VEC.len()..])
                .next()
                .and_then(parse_int);
            let mode = mode
                .and_then(|m| u32::try_from(m).ok())
                .ok_or_else(|| self.err(ln, "OUTPUT FOR EIGENVECTOR without a mode number"))?;
            let eig = self
                .res
                .subcases
                .iter()
                .find(|s| s.id == self.subcase)
                .and_then(|s| {
                    s.eigenvalues
                        .iter()
                        .find(|r| r.mode == mode)
                        .map(|r| r.eigenvalue)
                });
            return Ok(Some(State::Vector(Eigenvector {
                mode,
                eigenvalue: eig,
                cd: Some(Vec::new()),
                ..Default::default()
            })));
        }
        if find(line, GPWG_TITLE).is_some() {
            self.res.saw("GRID POINT WEIGHT GENERATOR");
            return Ok(Some(State::Gpwg {
                reference: 0,
                rows: Vec::new(),
                budget: 40,
            }));
        }
        if find(line, PART_SPACED).is_some() || trim(line) == PART_PLAIN {
            self.res.saw("MODAL PARTICIPATION FACTORS");
            return Ok(Some(State::Part(ParticipationTable {
                reference_grid: None,
                modes: Vec::new(),
                factors: Vec::new(),
            })));
        }
        if find(line, b"E F F E C T I V E   M O D A L   M A S S").is_some()
            || find(line, b"MODAL EFFECTIVE MASS").is_some()
            || find(line, b"M O D A L   E F F E C T I V E   M A S S").is_some()
        {
            self.res.saw("MODAL EFFECTIVE MASS");
            return Ok(Some(State::Idle));
        }
        Ok(None)
    }

    /// Parse an eigenvector data row into `v`; `false` when the line is not one.
    fn vector_row(&self, line: &[u8], ln: usize, v: &mut Eigenvector) -> Result<bool> {
        // Fast path: the MSC/NX fixed layout with all six values present.
        if v.cd.is_none() {
            if let Some((id, x)) = fixed_grid_row(line) {
                v.ids.push(id);
                v.kinds.push(PointKind::Grid);
                v.values.push(x);
                return Ok(true);
            }
        }
        let mut it = tokens(line);
        let Some(t0) = it.next() else {
            return Ok(false);
        };
        let Some(id) = parse_int(t0) else {
            return Ok(false);
        };
        let Some(t1) = it.next() else {
            return Ok(false);
        };
        let id =
            u32::try_from(id).map_err(|_| self.err(ln, format!("point id {id} is negative")))?;
        if let Some(cd) = v.cd.as_mut() {
            // MYSTRAN: GRID, COORD SYS, six values.
            let Some(sys) = parse_int(t1) else {
                return Ok(false);
            };
            let mut vals = [0.0; 6];
            let mut n = 0;
            for t in it {
                if n == 6 {
                    return Err(self.err(ln, "eigenvector row has more than 6 values"));
                }
                vals[n] = self.num(t, ln)?;
                n += 1;
            }
            if n != 6 {
                return Err(self.err(
                    ln,
                    format!("eigenvector row of grid {id} has {n} values, expected 6"),
                ));
            }
            cd.push(u32::try_from(sys).map_err(|_| self.err(ln, "negative coordinate system"))?);
            v.ids.push(id);
            v.kinds.push(PointKind::Grid);
            v.values.push(vals);
            return Ok(true);
        }
        if t1.len() != 1 || !t1[0].is_ascii_uppercase() {
            return Ok(false);
        }
        let kind = match t1[0] {
            b'G' => PointKind::Grid,
            b'S' => PointKind::Scalar,
            c => PointKind::Other(c),
        };
        // Values: whitespace split when all six are present, else fixed columns.
        let mut vals = [0.0; 6];
        let mut n = 0;
        let mut all = true;
        for t in it {
            if n == 6 {
                return Err(self.err(ln, "eigenvector row has more than 6 values"));
            }
            vals[n] = self.num(t, ln)?;
            n += 1;
        }
        let mut present = [true; 6];
        if n < 6 {
            all = false;
            const C: [(usize, usize); 6] = [
                (24, 40),
                (40, 55),
                (55, 70),
                (70, 85),
                (85, 100),
                (100, 115),
            ];
            for (k, (a, b)) in C.iter().enumerate() {
                let f = trim(cols(line, *a, *b));
                if f.is_empty() {
                    present[k] = false;
                    vals[k] = 0.0;
                } else {
                    vals[k] = self.num(f, ln)?;
                }
            }
            if kind == PointKind::Grid && n == 0 {
                return Err(self.err(ln, format!("eigenvector row of grid {id} has no values")));
            }
        }
        if kind == PointKind::Scalar {
            for k in 0..6 {
                if !all && !present[k] {
                    break;
                }
                let mut s = [0.0; 6];
                s[0] = vals[k];
                v.ids.push(id + k as u32);
                v.kinds.push(PointKind::Scalar);
                v.values.push(s);
            }
            return Ok(true);
        }
        v.ids.push(id);
        v.kinds.push(kind);
        v.values.push(vals);
        Ok(true)
    }

    fn num(&self, t: &[u8], ln: usize) -> Result<f64> {
        match parse_real(t) {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(self.err(
                ln,
                format!("`{}` is not a finite number", String::from_utf8_lossy(t)),
            )),
        }
    }
}

fn is_eig_header(l: &[u8]) -> bool {
    find(l, b"MODE").is_some()
        || find(l, b"NO.").is_some()
        || find(l, b"ORDER").is_some()
        || find(l, b"NUMBER").is_some()
        || find(l, b"AUGMENTATION").is_some()
}

fn is_part_header(up: &[u8]) -> bool {
    find(up, b"MODE").is_some()
        || find(up, b"NO.").is_some()
        || find(up, b"NUM").is_some()
        || find(up, b"DIMENSIONLESS").is_some()
        || find(up, b"COORDINATE").is_some()
}

fn eig_row(line: &[u8]) -> Option<EigenvalueRow> {
    let mut it = tokens(line);
    let mode = u32::try_from(parse_int(it.next()?)?).ok()?;
    let order = u32::try_from(parse_int(it.next()?)?).ok()?;
    let mut v = [0.0; 5];
    for x in &mut v {
        let t = it.next()?;
        if !t.contains(&b'.') {
            return None;
        }
        *x = parse_real(t)?;
    }
    if it.next().is_some() {
        return None;
    }
    Some(EigenvalueRow {
        mode,
        order,
        eigenvalue: v[0],
        radians: v[1],
        cycles: v[2],
        generalized_mass: v[3],
        generalized_stiffness: v[4],
    })
}

/// An MSC/NX eigenvector row of a grid in the fixed print layout: point id
/// ending in column 14, `G` in column 21, six values in the 15-character
/// fields from column 25 (docs/nastran.md section b). `None` for anything else (blank
/// rotation columns, scalar points, MYSTRAN, odd spacing): the token path
/// then reads the line.
#[inline]
fn fixed_grid_row(line: &[u8]) -> Option<(u32, [f64; 6])> {
    if line.len() <= 100 || line.len() > 115 || line[20] != b'G' {
        return None;
    }
    if line[14..20].iter().any(|c| *c != b' ') || line[21..24].iter().any(|c| *c != b' ') {
        return None;
    }
    let id = parse_fixed_uint(&line[..14])?;
    let f = |a: usize, b: usize| parse_fixed_real(cols(line, a, b));
    Some((
        id,
        [
            f(24, 40)?,
            f(40, 55)?,
            f(55, 70)?,
            f(70, 85)?,
            f(85, 100)?,
            f(100, 115)?,
        ],
    ))
}
