//! OUTPUT2 geometry tables (docs/nastran.md section g.8): GEOM1 (GRID, CORD2x, CORD1x),
//! GEOM2 (CONM2), GEOM4 (SPC, SPC1) and PVT0 (PARAM WTMASS, GRDPNT),
//! decoded into the same [`Deck`] the bulk-data reader fills.

use super::*;

/// The 3-word record key of a GEOM table record (docs/nastran.md section g.8); `None`
/// for a record shorter than the key.
pub(super) fn geom_key(op: &Op2, d: &[u8]) -> Option<(i64, i64, i64)> {
    Some((op.int(d, 0)?, op.int(d, 1)?, op.int(d, 2)?))
}

/// One fixed-size record of a GEOM table, at word `b` of the record `d`:
/// its fields read by word offset, with the readers' defaults (0 for a
/// missing or negative id, 0.0 for a missing real).
#[derive(Clone, Copy)]
struct Record<'a, 'p> {
    op: &'a Op2<'p>,
    d: &'a [u8],
    b: usize,
}

impl Record<'_, '_> {
    /// Word `i` as an integer.
    fn int(&self, i: usize) -> Option<i64> {
        self.op.int(self.d, self.b + i)
    }

    /// Word `i` as an id (grid, coordinate system, set): 0 when missing or
    /// not a `u32`.
    fn id(&self, i: usize) -> u32 {
        self.int(i).and_then(|v| u32::try_from(v).ok()).unwrap_or(0)
    }

    /// Word `i` as a real: 0.0 when missing.
    fn real(&self, i: usize) -> f64 {
        self.op.real(self.d, self.b + i).unwrap_or(0.0)
    }

    /// The 64-bit real starting at word `i` (two words of a single-precision
    /// file): 0.0 when missing.
    fn real64(&self, i: usize) -> f64 {
        self.op
            .real64_at(self.d, (self.b + i) * self.op.w)
            .unwrap_or(0.0)
    }
}

/// The records of `size` words after the 3-word key of the GEOM record `d`
/// (a trailing partial record is ignored).
fn records<'a, 'p>(
    op: &'a Op2<'p>,
    d: &'a [u8],
    size: usize,
) -> impl Iterator<Item = Record<'a, 'p>> {
    let n = op.words(d).saturating_sub(3) / size;
    (0..n).map(move |k| Record {
        op,
        d,
        b: 3 + size * k,
    })
}

/// The CORD1x / CORD2x type word: 2 cylindrical, 3 spherical, else rectangular.
fn coord_kind(t: Option<i64>) -> CoordKind {
    match t {
        Some(2) => CoordKind::Cylindrical,
        Some(3) => CoordKind::Spherical,
        _ => CoordKind::Rectangular,
    }
}

/// GEOM1 (docs/nastran.md section g.8): GRID (4501, 45, 1: ID, CP, X1-X3,
/// CD, PS, SEID; 4501, 45, 1120001 with X1-X3 as float64), CORD2R/C/S
/// (2101, 21, 8; 2001, 20, 9; 2201, 22, 10: CID, type, 2, RID, A, B, C) and
/// CORD1R/C/S (1801, 18, 5; 1701, 17, 6; 1901, 19, 7: CID, type, 1, G1-G3).
pub(super) fn geom1(op: &Op2, d: &[u8], geo: &mut Deck) -> Result<()> {
    let Some(key) = geom_key(op, d) else {
        return Ok(());
    };
    match key {
        (4501, 45, 1) => grids(op, d, geo, 8, |r| [r.real(2), r.real(3), r.real(4)], 5),
        (4501, 45, 1120001) if op.w == 4 => grids(
            op,
            d,
            geo,
            11,
            |r| [r.real64(2), r.real64(4), r.real64(6)],
            8,
        ),
        (2101, 21, 8) | (2001, 20, 9) | (2201, 22, 10) => {
            for r in records(op, d, 13) {
                let mut abc = [[0.0; 3]; 3];
                for (p, row) in abc.iter_mut().enumerate() {
                    for (q, x) in row.iter_mut().enumerate() {
                        *x = r.real(4 + 3 * p + q);
                    }
                }
                let cid = r.id(0);
                let def = CoordDef::Points { rid: r.id(3), abc };
                let kind = coord_kind(r.int(1));
                geo.coords.insert(cid, CoordCard { cid, kind, def });
            }
        }
        (1801, 18, 5) | (1701, 17, 6) | (1901, 19, 7) => {
            for r in records(op, d, 6) {
                let cid = r.id(0);
                let def = CoordDef::Grids([r.id(3), r.id(4), r.id(5)]);
                let kind = coord_kind(r.int(1));
                geo.coords.insert(cid, CoordCard { cid, kind, def });
            }
        }
        _ => {}
    }
    Ok(())
}

/// GRID records of `size` words: ID, CP, the position `x` read from the
/// record, CD at word `cd`.
fn grids(
    op: &Op2,
    d: &[u8],
    geo: &mut Deck,
    size: usize,
    x: impl Fn(&Record) -> [f64; 3],
    cd: usize,
) {
    for r in records(op, d, size) {
        let card = GridCard {
            cp: r.id(1),
            x: x(&r),
            cd: r.id(cd),
        };
        geo.grids.insert(r.id(0), card);
    }
}

/// GEOM2: CONM2 (1501, 15, 64: EID, G, CID, M, X1-3, I11, I21, I22, I31,
/// I32, I33).
pub(super) fn geom2(op: &Op2, d: &[u8], geo: &mut Deck) -> Result<()> {
    if geom_key(op, d) == Some((1501, 15, 64)) {
        for r in records(op, d, 13) {
            geo.conm2.push(Conm2 {
                eid: r.id(0),
                grid: r.id(1),
                cid: r.int(2).unwrap_or(0),
                mass: r.real(3),
                offset: [r.real(4), r.real(5), r.real(6)],
                inertia: [
                    r.real(7),
                    r.real(8),
                    r.real(9),
                    r.real(10),
                    r.real(11),
                    r.real(12),
                ],
            });
        }
    }
    Ok(())
}

/// GEOM4: SPC (5501, 55, 16: SID, G, C, D) and SPC1 (5481, 58, 12: SID, C,
/// G1 ... -1), for the clamped grids.
pub(super) fn geom4(op: &Op2, d: &[u8], geo: &mut Deck) {
    let Some(key) = geom_key(op, d) else {
        return;
    };
    match key {
        (5501, 55, 16) => {
            for r in records(op, d, 4) {
                let c = r.int(2).unwrap_or(0);
                geo.spcs.push((r.id(0), r.id(1), c.to_string()));
            }
        }
        (5481, 58, 12) => {
            // variable length: SID, C, then grids up to -1, repeated
            let nw = op.words(d);
            let u = |x: i64| u32::try_from(x).unwrap_or(0);
            let mut i = 3;
            while i + 2 < nw {
                let sid = op.int(d, i).unwrap_or(0);
                let c = op.int(d, i + 1).unwrap_or(0);
                i += 2;
                while i < nw {
                    let g = op.int(d, i).unwrap_or(-1);
                    i += 1;
                    if g < 0 {
                        break;
                    }
                    geo.spcs.push((u(sid), u(g), c.to_string()));
                }
            }
        }
        _ => {}
    }
}

/// PVT0: PARAM name/value pairs; dasfa needs WTMASS (real) and GRDPNT (integer).
pub(super) fn pvt0(op: &Op2, d: &[u8], geo: &mut Deck) {
    let want: HashMap<&[u8], bool> = [(&b"WTMASS  "[..], true), (&b"GRDPNT  "[..], false)]
        .into_iter()
        .collect();
    for (key, is_real) in want {
        let step = if op.w == 8 { 16 } else { 8 };
        let mut i = 0;
        while i + step <= d.len() {
            let name = if op.w == 8 {
                [&d[i..i + 4], &d[i + 8..i + 12]].concat()
            } else {
                d[i..i + 8].to_vec()
            };
            if name == key {
                let wi = (i + step) / op.w + 1; // after the type word (1 int, 2 real)
                let v = if is_real {
                    op.real(d, wi).map(|x| format!("{x:e}"))
                } else {
                    op.int(d, wi).map(|x| x.to_string())
                };
                if let Some(v) = v {
                    let k = String::from_utf8_lossy(key).trim().to_string();
                    geo.params.insert(k, v);
                }
                break;
            }
            i += op.w;
        }
    }
}
