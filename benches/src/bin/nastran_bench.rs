//! NASTRAN reader benchmark helper (driven by `benches/nastran/bench.py`).
//!
//! `nastran_bench gen DIR N_GRIDS N_MODES` writes `big.f06`, `big.pch`,
//! `big.op2` (32-bit little-endian, split records) and `big.bdf` with the
//! same synthetic eigenvectors; `nastran_bench parse FILE [BDF]` reads one
//! with dasfa and prints `bytes seconds peak_rss_kib n_modes cpu_seconds` (and builds the
//! ModalData when BDF is given).

use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Instant;

use dasfa_core::io::nastran;
use dasfa_core::io::ModalSource;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let r = match a.get(1).map(String::as_str) {
        Some("gen") if a.len() == 5 => gen(
            Path::new(&a[2]),
            a[3].parse().unwrap_or(1000),
            a[4].parse().unwrap_or(10),
        ),
        Some("parse") if a.len() >= 3 => parse(Path::new(&a[2]), a.get(3).map(Path::new)),
        Some("dump") if a.len() == 3 => dump(Path::new(&a[2])),
        _ => {
            eprintln!("usage: nastran_bench gen DIR N_GRIDS N_MODES | parse FILE [BDF]");
            std::process::exit(2)
        }
    };
    if let Err(e) = r {
        eprintln!("{e}");
        std::process::exit(1);
    }
}

/// Print grid id, CD, basic position and the basic translations of mode 1
/// (one line per grid), for one-off checks of the CD -> basic rotation.
fn dump(file: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let src = ModalSource {
        path: file.to_path_buf(),
        ..Default::default()
    };
    let (res, deck) = nastran::load(&src, None)?;
    let d = nastran::to_modal(&res, deck.as_ref(), &src)?;
    let deck = deck.ok_or("no geometry")?;
    let s = d.shapes.as_ref().ok_or("no shapes")?;
    for (j, g) in d.node_ids.iter().enumerate() {
        let p = d.positions[j];
        let v = s.at(0, j);
        let cd = deck.grids.get(&g.0).map_or(0, |c| c.cd);
        println!(
            "{} {cd} {} {} {} {} {} {}",
            g.0, p.x, p.y, p.z, v[0], v[1], v[2]
        );
    }
    Ok(())
}

/// User + system CPU time of this process, s (from /proc/self/stat, 100 Hz ticks).
fn cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            let rest = &s[s.rfind(')')? + 2..];
            let f: Vec<&str> = rest.split_whitespace().collect();
            let u: f64 = f.get(11)?.parse().ok()?;
            let k: f64 = f.get(12)?.parse().ok()?;
            Some((u + k) / 100.0)
        })
        .unwrap_or(0.0)
}

fn peak_rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn parse(file: &Path, bdf: Option<&Path>) -> Result<(), Box<dyn std::error::Error>> {
    let bytes = std::fs::metadata(file)?.len();
    let t = Instant::now();
    let res = nastran::read_results(file, None)?;
    let n: usize = res.subcases.iter().map(|s| s.vectors.len()).sum();
    if let Some(b) = bdf {
        let src = ModalSource {
            path: file.to_path_buf(),
            bdf: Some(b.to_path_buf()),
            ..Default::default()
        };
        let deck = nastran::bdf::read_bdf(b)?;
        let d = nastran::to_modal(&res, Some(&deck), &src)?;
        assert_eq!(d.n_modes(), n);
    }
    let s = t.elapsed().as_secs_f64();
    println!("{bytes} {s:.6} {} {n} {:.3}", peak_rss_kib(), cpu_seconds());
    Ok(())
}

/// Fortran-style `-1.234567E+01` (13 characters).
fn e13(x: f64, out: &mut Vec<u8>) {
    if x == 0.0 {
        out.extend_from_slice(b" 0.000000E+00");
        return;
    }
    let neg = x < 0.0;
    let a = x.abs();
    let mut e = a.log10().floor() as i32;
    let mut m = (a / 10f64.powi(e) * 1e6).round() as u64;
    if m >= 10_000_000 {
        m /= 10;
        e += 1;
    }
    out.push(if neg { b'-' } else { b' ' });
    out.push(b'0' + (m / 1_000_000) as u8);
    out.push(b'.');
    let frac = m % 1_000_000;
    out.extend_from_slice(format!("{frac:06}").as_bytes());
    out.push(b'E');
    out.push(if e < 0 { b'-' } else { b'+' });
    out.extend_from_slice(format!("{:02}", e.abs()).as_bytes());
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn value(rng: &mut Lcg) -> f64 {
    let v = rng.next();
    // a few exact zeros, a spread of magnitudes
    if v.abs() < 0.02 {
        0.0
    } else {
        v * 10f64.powi((v * 1000.0) as i32 % 5)
    }
}

#[allow(clippy::needless_range_loop)]
fn gen(dir: &Path, ng: usize, nm: usize) -> Result<(), Box<dyn std::error::Error>> {
    std::fs::create_dir_all(dir)?;
    let freqs: Vec<f64> = (0..nm).map(|k| 1.0 + 3.0 * k as f64).collect();
    let eig: Vec<f64> = freqs
        .iter()
        .map(|f| (2.0 * std::f64::consts::PI * f).powi(2))
        .collect();
    // bdf
    {
        let mut w = BufWriter::new(std::fs::File::create(dir.join("big.bdf"))?);
        writeln!(
            w,
            "SOL 103\nCEND\nBEGIN BULK\nEIGRL   1                       {nm}"
        )?;
        for g in 1..=ng {
            writeln!(
                w,
                "GRID    {g:>8}       0{:>8.3}{:>8.3}{:>8.3}",
                (g % 1000) as f64 * 0.01,
                (g / 1000) as f64 * 0.01,
                0.0
            )?;
        }
        writeln!(w, "CONM2   {:>8}{:>8}       0     1.0", 1, 1)?;
        writeln!(w, "ENDDATA")?;
    }
    // f06
    {
        let mut w = BufWriter::with_capacity(1 << 20, std::fs::File::create(dir.join("big.f06"))?);
        let mut page = 1;
        let header = |w: &mut BufWriter<std::fs::File>, page: &mut usize| -> std::io::Result<()> {
            writeln!(w, "1    SYNTHETIC BENCHMARK                                                    DECEMBER  12, 2026  MSC Nastran  3/14/14   PAGE {:>5}", *page)?;
            writeln!(w, "      MODES")?;
            writeln!(w, "0                                                                                                            SUBCASE 1")?;
            *page += 1;
            Ok(())
        };
        header(&mut w, &mut page)?;
        writeln!(
            w,
            "                                              R E A L   E I G E N V A L U E S"
        )?;
        writeln!(w, "   MODE    EXTRACTION      EIGENVALUE            RADIANS             CYCLES            GENERALIZED         GENERALIZED")?;
        writeln!(w, "    NO.       ORDER                                                                       MASS              STIFFNESS")?;
        let mut line = Vec::with_capacity(160);
        for k in 0..nm {
            line.clear();
            line.extend_from_slice(format!("{:>9}{:>10}        ", k + 1, k + 1).as_bytes());
            for x in [eig[k], eig[k].sqrt(), freqs[k], 1.0, eig[k]] {
                e13(x, &mut line);
                line.extend_from_slice(b"       ");
            }
            line.push(b'\n');
            w.write_all(&line)?;
        }
        let mut rng = Lcg(42);
        for k in 0..nm {
            for (r, g) in (1..=ng).enumerate() {
                if r % 50 == 0 {
                    header(&mut w, &mut page)?;
                    line.clear();
                    line.extend_from_slice(b"      EIGENVALUE =");
                    e13(eig[k], &mut line);
                    line.extend_from_slice(b"\n          CYCLES =");
                    e13(freqs[k], &mut line);
                    line.extend_from_slice(format!("         R E A L   E I G E N V E C T O R   N O . {:>10}\n \n      POINT ID.   TYPE          T1             T2             T3             R1             R2             R3\n", k + 1).as_bytes());
                    w.write_all(&line)?;
                }
                line.clear();
                line.extend_from_slice(format!("{g:>14}      G    ").as_bytes());
                for _ in 0..6 {
                    line.extend_from_slice(b"  ");
                    e13(value(&mut rng), &mut line);
                }
                line.push(b'\n');
                w.write_all(&line)?;
            }
        }
    }
    // pch
    {
        let mut w = BufWriter::with_capacity(1 << 20, std::fs::File::create(dir.join("big.pch"))?);
        let mut rng = Lcg(42);
        let mut n = 0usize;
        let mut line = Vec::with_capacity(100);
        let put =
            |w: &mut BufWriter<std::fs::File>, body: &[u8], n: &mut usize| -> std::io::Result<()> {
                *n += 1;
                let mut l = body.to_vec();
                l.resize(72, b' ');
                l.extend_from_slice(format!("{:>8}\n", *n).as_bytes());
                w.write_all(&l)
            };
        for k in 0..nm {
            for h in [
                "$TITLE   = SYNTHETIC",
                "$SUBTITLE=",
                "$LABEL   =",
                "$EIGENVECTOR",
                "$REAL OUTPUT",
                "$SUBCASE ID =           1",
            ] {
                put(&mut w, h.as_bytes(), &mut n)?;
            }
            put(
                &mut w,
                format!("$EIGENVALUE = {:>14.7E}  MODE = {:>5}", eig[k], k + 1).as_bytes(),
                &mut n,
            )?;
            for g in 1..=ng {
                let v: Vec<f64> = (0..6).map(|_| value(&mut rng)).collect();
                line.clear();
                line.extend_from_slice(format!("{g:>10}       G").as_bytes());
                for x in &v[..3] {
                    line.extend_from_slice(b"     ");
                    e13(*x, &mut line);
                }
                put(&mut w, &line, &mut n)?;
                line.clear();
                line.extend_from_slice(b"-CONT-            ");
                for x in &v[3..] {
                    line.extend_from_slice(b"     ");
                    e13(*x, &mut line);
                }
                put(&mut w, &line, &mut n)?;
            }
        }
    }
    // op2 (32-bit LE, PARAM,POST,-1 header, LAMA + OUGV1, records split at 16384 words)
    {
        let mut w = BufWriter::with_capacity(1 << 20, std::fs::File::create(dir.join("big.op2"))?);
        let rec = |w: &mut BufWriter<std::fs::File>, b: &[u8]| -> std::io::Result<()> {
            let n = (b.len() as u32).to_le_bytes();
            w.write_all(&n)?;
            w.write_all(b)?;
            w.write_all(&n)
        };
        let mk = |w: &mut BufWriter<std::fs::File>, v: i32| rec(w, &v.to_le_bytes());
        let ints = |v: &[i32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
        mk(&mut w, 3)?;
        rec(&mut w, &ints(&[12, 12, 26]))?;
        mk(&mut w, 7)?;
        rec(&mut w, b"NASTRAN FORT TAPE ID CODE - ")?;
        mk(&mut w, 2)?;
        rec(&mut w, b"XXXXXXXX")?;
        mk(&mut w, -1)?;
        mk(&mut w, 0)?;
        let header = |approach: i32, table: i32, mode: i32, eig: f32, nw: i32| -> Vec<u8> {
            let mut h = vec![0u8; 146 * 4];
            let mut put_i =
                |i: usize, v: i32| h[4 * i..4 * i + 4].copy_from_slice(&v.to_le_bytes());
            put_i(0, approach);
            put_i(1, table);
            put_i(3, 1);
            put_i(4, mode);
            put_i(8, 1);
            put_i(9, nw);
            h[20..24].copy_from_slice(&eig.to_le_bytes());
            for b in &mut h[200..584] {
                *b = b' ';
            }
            h
        };
        let table = |w: &mut BufWriter<std::fs::File>,
                     name: &[u8; 8],
                     sub: &[u8; 8],
                     pairs: Vec<(Vec<u8>, Vec<u8>)>|
         -> std::io::Result<()> {
            mk(w, 2)?;
            rec(w, name)?;
            mk(w, -1)?;
            mk(w, 7)?;
            rec(w, &ints(&[101, 0, 0, 0, 0, 0, 0]))?;
            mk(w, -2)?;
            mk(w, 1)?;
            mk(w, 0)?;
            let mut s = sub.to_vec();
            s.extend(ints(&[12, 12, 26, 0, 1]));
            mk(w, (s.len() / 4) as i32)?;
            rec(w, &s)?;
            let mut k = -3;
            for (h, d) in pairs {
                for part in [h, d] {
                    mk(w, k)?;
                    mk(w, 1)?;
                    mk(w, 0)?;
                    for c in part.chunks(16384 * 4) {
                        mk(w, (c.len() / 4) as i32)?;
                        rec(w, c)?;
                    }
                    k -= 1;
                }
            }
            mk(w, k)?;
            mk(w, 1)?;
            mk(w, 0)?;
            mk(w, 0)
        };
        let mut lama = Vec::new();
        for k in 0..nm {
            lama.extend(ints(&[k as i32 + 1, k as i32 + 1]));
            for x in [eig[k], eig[k].sqrt(), freqs[k], 1.0, eig[k]] {
                lama.extend((x as f32).to_le_bytes());
            }
        }
        table(
            &mut w,
            b"LAMA    ",
            b"LAMA    ",
            vec![(header(21, 6, 0, 0.0, 7), lama)],
        )?;
        let mut rng = Lcg(42);
        // OUGV1, streamed mode by mode (one header/data pair each)
        mk(&mut w, 2)?;
        rec(&mut w, b"OUGV1   ")?;
        mk(&mut w, -1)?;
        mk(&mut w, 7)?;
        rec(&mut w, &ints(&[101, 0, (ng * 6) as i32, 0, 0, 0, 1]))?;
        mk(&mut w, -2)?;
        mk(&mut w, 1)?;
        mk(&mut w, 0)?;
        let mut s = b"OUGV1   ".to_vec();
        s.extend(ints(&[12, 12, 26, 0, 1]));
        mk(&mut w, 7)?;
        rec(&mut w, &s)?;
        let mut kk = -3;
        let mut d = Vec::with_capacity(ng * 32);
        for k in 0..nm {
            d.clear();
            for g in 1..=ng {
                d.extend(((g * 10 + 1) as i32).to_le_bytes());
                d.extend(1i32.to_le_bytes());
                for _ in 0..6 {
                    // the same 7-digit values as the text files
                    let mut t = Vec::with_capacity(13);
                    e13(value(&mut rng), &mut t);
                    let x: f64 = std::str::from_utf8(&t)
                        .unwrap_or("0")
                        .trim()
                        .parse()
                        .unwrap_or(0.0);
                    d.extend((x as f32).to_le_bytes());
                }
            }
            for part in [header(21, 7, k as i32 + 1, eig[k] as f32, 8), d.clone()] {
                mk(&mut w, kk)?;
                mk(&mut w, 1)?;
                mk(&mut w, 0)?;
                for c in part.chunks(16384 * 4) {
                    mk(&mut w, (c.len() / 4) as i32)?;
                    rec(&mut w, c)?;
                }
                kk -= 1;
            }
        }
        mk(&mut w, kk)?;
        mk(&mut w, 1)?;
        mk(&mut w, 0)?;
        mk(&mut w, 0)?;
        mk(&mut w, 0)?;
    }
    Ok(())
}
