//! OUTPUT2 geometry tables (docs/nastran.md section g.8): GEOM1 (GRID, CORD2x, CORD1x),
//! GEOM2 (CONM2), GEOM4 (SPC, SPC1) and PVT0 (PARAM WTMASS, GRDPNT),
//! decoded into the same [`Deck`] the bulk-data reader fills.

use super::*;

/// The 3-word record key of a GEOM table record (docs/nastran.md section g.8); `None`
/// for a record shorter than the key.
pub(super) fn geom_key(op: &Op2, d: &[u8]) -> Option<(i64, i64, i64)> {
    Some((op.int(d, 0)?, op.int(d, 1)?, op.int(d, 2)?))
}

pub(super) fn geom1(op: &Op2, d: &[u8], geo: &mut Deck) -> Result<()> {
    let nw = op.words(d);
    let Some(key) = geom_key(op, d) else {
        return Ok(());
    };
    let body = 3;
    let uid = |x: Option<i64>| x.and_then(|v| u32::try_from(v).ok()).unwrap_or(0);
    match key {
        (4501, 45, 1) => {
            for k in 0..(nw - body) / 8 {
                let b = body + 8 * k;
                let id = uid(op.int(d, b));
                let x = [
                    op.real(d, b + 2).unwrap_or(0.0),
                    op.real(d, b + 3).unwrap_or(0.0),
                    op.real(d, b + 4).unwrap_or(0.0),
                ];
                let cd = op.int(d, b + 5).unwrap_or(0);
                geo.grids.insert(
                    id,
                    GridCard {
                        cp: uid(op.int(d, b + 1)),
                        x,
                        cd: u32::try_from(cd).unwrap_or(0),
                    },
                );
            }
        }
        (4501, 45, 1120001) if op.w == 4 => {
            for k in 0..(nw - body) / 11 {
                let b = body + 11 * k;
                let id = uid(op.int(d, b));
                let x0 = (b + 2) * 4;
                let x = [
                    op.real64_at(d, x0).unwrap_or(0.0),
                    op.real64_at(d, x0 + 8).unwrap_or(0.0),
                    op.real64_at(d, x0 + 16).unwrap_or(0.0),
                ];
                let cd = op.int(d, b + 8).unwrap_or(0);
                geo.grids.insert(
                    id,
                    GridCard {
                        cp: uid(op.int(d, b + 1)),
                        x,
                        cd: u32::try_from(cd).unwrap_or(0),
                    },
                );
            }
        }
        (2101, 21, 8) | (2001, 20, 9) | (2201, 22, 10) => {
            for k in 0..(nw - body) / 13 {
                let b = body + 13 * k;
                let kind = match op.int(d, b + 1) {
                    Some(2) => CoordKind::Cylindrical,
                    Some(3) => CoordKind::Spherical,
                    _ => CoordKind::Rectangular,
                };
                let mut abc = [[0.0; 3]; 3];
                for (p, row) in abc.iter_mut().enumerate() {
                    for (q, x) in row.iter_mut().enumerate() {
                        *x = op.real(d, b + 4 + 3 * p + q).unwrap_or(0.0);
                    }
                }
                let cid = uid(op.int(d, b));
                geo.coords.insert(
                    cid,
                    CoordCard {
                        cid,
                        kind,
                        def: CoordDef::Points {
                            rid: uid(op.int(d, b + 3)),
                            abc,
                        },
                    },
                );
            }
        }
        (1801, 18, 5) | (1701, 17, 6) | (1901, 19, 7) => {
            for k in 0..(nw - body) / 6 {
                let b = body + 6 * k;
                let kind = match op.int(d, b + 1) {
                    Some(2) => CoordKind::Cylindrical,
                    Some(3) => CoordKind::Spherical,
                    _ => CoordKind::Rectangular,
                };
                let cid = uid(op.int(d, b));
                let g = [
                    uid(op.int(d, b + 3)),
                    uid(op.int(d, b + 4)),
                    uid(op.int(d, b + 5)),
                ];
                geo.coords.insert(
                    cid,
                    CoordCard {
                        cid,
                        kind,
                        def: CoordDef::Grids(g),
                    },
                );
            }
        }
        _ => {}
    }
    Ok(())
}

pub(super) fn geom2(op: &Op2, d: &[u8], geo: &mut Deck) -> Result<()> {
    let nw = op.words(d);
    let Some(key) = geom_key(op, d) else {
        return Ok(());
    };
    if key == (1501, 15, 64) {
        for k in 0..(nw - 3) / 13 {
            let b = 3 + 13 * k;
            let r = |i| op.real(d, b + i).unwrap_or(0.0);
            geo.conm2.push(Conm2 {
                eid: op
                    .int(d, b)
                    .and_then(|v| u32::try_from(v).ok())
                    .unwrap_or(0),
                grid: op
                    .int(d, b + 1)
                    .and_then(|v| u32::try_from(v).ok())
                    .unwrap_or(0),
                cid: op.int(d, b + 2).unwrap_or(0),
                mass: r(3),
                offset: [r(4), r(5), r(6)],
                inertia: [r(7), r(8), r(9), r(10), r(11), r(12)],
            });
        }
    }
    Ok(())
}

/// GEOM4: SPC (5501, 55, 16: SID, G, C, D) and SPC1 (5481, 58, 12: SID, C,
/// G1 ... -1), for the clamped grids.
pub(super) fn geom4(op: &Op2, d: &[u8], geo: &mut Deck) {
    let nw = op.words(d);
    let Some(key) = geom_key(op, d) else {
        return;
    };
    let u = |x: i64| u32::try_from(x).unwrap_or(0);
    match key {
        (5501, 55, 16) => {
            for k in 0..(nw - 3) / 4 {
                let b = 3 + 4 * k;
                let (sid, g, c) = (
                    op.int(d, b).unwrap_or(0),
                    op.int(d, b + 1).unwrap_or(0),
                    op.int(d, b + 2).unwrap_or(0),
                );
                geo.spcs.push((u(sid), u(g), c.to_string()));
            }
        }
        (5481, 58, 12) => {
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
