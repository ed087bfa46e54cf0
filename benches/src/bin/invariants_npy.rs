//! Times `ModalData::invariants_lumped` on a component read from `.npy` files
//! (the dasfa side of `benches/compare_numpy.py`).
//!
//! Usage: `invariants_npy DIR REPEATS`. `DIR` holds `positions.npy` (N, 3, m),
//! `masses.npy` (N, kg), `shapes.npy` (K, N, 6), optionally
//! `rotary_inertia.npy` (N, 3, 3, kg m^2). The reference point is the origin.
//! Writes `L_dasfa.npy`, `H_dasfa.npy` (3, K) and `gm_dasfa.npy` (K) into
//! `DIR` and prints one JSON line: `{"n_nodes", "n_modes", "threads", "times_s": [...],
//! "times_before_s": [...], "before_max_rel_diff"}`, where "before" is the
//! participation pass as it was before the node-blocked kernel, timed in the
//! same run, interleaved.
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use dasfa_benches::before::participation_before;

use dasfa_core::io::npy::{read_npy, write_npy};
use dasfa_core::modal::{GridId, ModalData, ModeShapes};
use nalgebra::{Matrix3, Vector3};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("invariants_npy: {e}");
            ExitCode::FAILURE
        }
    }
}

fn shape_is(a: &dasfa_core::io::npy::NpyArray, want: &[usize], p: &Path) -> Result<(), String> {
    if a.shape != want {
        return Err(format!(
            "{}: shape {:?}, expected {:?}",
            p.display(),
            a.shape,
            want
        ));
    }
    Ok(())
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(dir), Some(reps)) = (args.get(1), args.get(2)) else {
        return Err("usage: invariants_npy DIR REPEATS".into());
    };
    let dir = PathBuf::from(dir);
    let reps: usize = reps
        .parse()
        .map_err(|_| format!("REPEATS `{reps}` is not a count"))?;
    let read = |name: &str| {
        let p = dir.join(name);
        read_npy(&p).map(|a| (a, p)).map_err(|e| e.to_string())
    };
    let (pos, pp) = read("positions.npy")?;
    let n = pos.shape.first().copied().unwrap_or(0);
    shape_is(&pos, &[n, 3], &pp)?;
    let (mass, mp) = read("masses.npy")?;
    shape_is(&mass, &[n], &mp)?;
    let (sh, sp) = read("shapes.npy")?;
    let k = sh.shape.first().copied().unwrap_or(0);
    shape_is(&sh, &[k, n, 6], &sp)?;
    let rot = if dir.join("rotary_inertia.npy").exists() {
        let (r, rp) = read("rotary_inertia.npy")?;
        shape_is(&r, &[n, 3, 3], &rp)?;
        Some(
            r.data
                .chunks_exact(9)
                .map(Matrix3::from_row_slice)
                .collect::<Vec<_>>(),
        )
    } else {
        None
    };
    let data = ModalData {
        name: dir.display().to_string(),
        node_ids: (1..=n as u32).map(GridId).collect(),
        positions: pos
            .data
            .chunks_exact(3)
            .map(|c| Vector3::new(c[0], c[1], c[2]))
            .collect(),
        masses: Some(mass.data),
        rotary_inertia: rot,
        clamped: vec![GridId(1)],
        frequencies_hz: (0..k).map(|i| 1.0 + i as f64).collect(),
        shapes: Some(ModeShapes::new(k, n, sh.data)?),
        ..ModalData::default()
    };
    data.validate().map_err(|e| e.to_string())?;
    let origin = Vector3::zeros();
    let mut times = Vec::with_capacity(reps);
    let mut times_before = Vec::with_capacity(reps);
    let mut inv = data.invariants_lumped(&origin).map_err(|e| e.to_string())?; // warm-up
    let mut before = participation_before(&data, &origin);
    // Interleaved, so that a load burst on the machine hits both alike.
    for _ in 0..reps {
        let t0 = Instant::now();
        inv = black_box(data.invariants_lumped(black_box(&origin))).map_err(|e| e.to_string())?;
        times.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        before = black_box(participation_before(black_box(&data), black_box(&origin)));
        times_before.push(t0.elapsed().as_secs_f64());
    }
    // The kernel before the optimisation must give the same numbers (to
    // rounding): difference relative to the largest entry of each row.
    let row = |kk: usize| {
        [
            inv.L[(0, kk)],
            inv.L[(1, kk)],
            inv.L[(2, kk)],
            inv.H[(0, kk)],
            inv.H[(1, kk)],
            inv.H[(2, kk)],
            inv.generalized_mass[kk],
        ]
    };
    let mut scale = [f64::MIN_POSITIVE; 7];
    for kk in 0..k {
        for (s, v) in scale.iter_mut().zip(row(kk)) {
            *s = s.max(v.abs());
        }
    }
    let mut before_err: f64 = 0.0;
    for (kk, c) in before.iter().enumerate() {
        for ((a, b), s) in c.iter().zip(row(kk)).zip(scale) {
            before_err = before_err.max((a - b).abs() / s);
        }
    }
    // nalgebra is column-major: a (3, K) C-order array is the transpose's data.
    let c_order = |m: &nalgebra::Matrix3xX<f64>| m.transpose().as_slice().to_vec();
    write_npy(&dir.join("L_dasfa.npy"), &[3, k], &c_order(&inv.L)).map_err(|e| e.to_string())?;
    write_npy(&dir.join("H_dasfa.npy"), &[3, k], &c_order(&inv.H)).map_err(|e| e.to_string())?;
    write_npy(&dir.join("gm_dasfa.npy"), &[k], &inv.generalized_mass).map_err(|e| e.to_string())?;
    println!(
        "{{\"n_nodes\": {n}, \"n_modes\": {k}, \"threads\": {}, \"times_s\": [{}], \"times_before_s\": [{}], \"before_max_rel_diff\": {before_err:e}}}",
        rayon::current_num_threads(),
        list(&times),
        list(&times_before),
    );
    Ok(())
}

fn list(t: &[f64]) -> String {
    t.iter()
        .map(|t| format!("{t:.9e}"))
        .collect::<Vec<_>>()
        .join(", ")
}
