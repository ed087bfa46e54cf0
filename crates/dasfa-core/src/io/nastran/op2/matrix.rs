//! OUTPUT2 matrices (docs/nastran.md section g.9): the dense 6 x N MEFFMASS matrices
//! (MPFACS, RBMASSS, ..., NX 8's INTMOD / MEFF), read column by column from
//! their string records, and what [`super::read_op2`] makes of them
//! (participation factors and the rigid mass matrix).

use super::*;

/// The MEFFMASS matrices (docs/nastran.md section g.9): participation factors 6 x N,
/// effective mass 6 x N, rigid-body mass 6 x 6, effective mass 6 x 6,
/// fractions, effective weight; and NX 8's modes x 6 pair INTMOD
/// (participation factors, signed) and MEFF (effective weights, the squares
/// of INTMOD divided by WTMASS). Read as dense matrices.
pub(super) const MEFF_MATRICES: [&str; 9] = [
    "MPFACS", "MEFMASS", "RBMASSS", "EFMASSS", "EFMFACS", "EFMFSMS", "MEFWTS", "INTMOD", "MEFF",
];

/// Largest matrix read (entries): the MEFFMASS matrices are 6 x modes.
const MAX_MATRIX: usize = 1 << 26;

/// An empty matrix sized by its 7-word trailer (number, ncols, nrows, form,
/// type, ...), with whether its values are float64.
pub(super) fn matrix_of(op: &Op2, name: &str, trailer: &[u8]) -> Result<(Op2Matrix, bool)> {
    let (Some(ncols), Some(nrows), Some(ty)) =
        (op.int(trailer, 1), op.int(trailer, 2), op.int(trailer, 4))
    else {
        return Err(op.err(format!(
            "{name}: matrix trailer of {} bytes, expected 7 words",
            trailer.len()
        )));
    };
    let (Ok(nc), Ok(nr)) = (usize::try_from(ncols), usize::try_from(nrows)) else {
        return Err(op.err(format!(
            "{name}: matrix trailer gives {nrows} rows x {ncols} columns"
        )));
    };
    if nc.checked_mul(nr).is_none_or(|n| n > MAX_MATRIX) {
        return Err(op.err(format!(
            "{name}: {nr} x {nc} is too large for a MEFFMASS matrix"
        )));
    }
    if !matches!(ty, 1 | 2) {
        return Err(op.err(format!(
            "{name}: matrix type {ty}; expected real single (1) or real double (2)"
        )));
    }
    let m = Op2Matrix {
        name: name.to_string(),
        nrows: nr,
        ncols: nc,
        values: vec![0.0; nr * nc],
    };
    Ok((m, ty == 2 || op.w == 8))
}

/// One string of column `j` (0-based): the 1-based first row, then
/// consecutive values (float64 for double matrices and 64-bit files, else float32).
pub(super) fn matrix_string(
    op: &Op2,
    m: &mut (Op2Matrix, bool),
    j: usize,
    rec: &[u8],
) -> Result<()> {
    let (m, double) = (&mut m.0, m.1);
    let err = |msg: String| op.err(format!("{}: column {}: {msg}", m.name, j + 1));
    if j >= m.ncols {
        return Err(err(format!(
            "column beyond the {} columns of the trailer",
            m.ncols
        )));
    }
    let row = op
        .int(rec, 0)
        .ok_or_else(|| err("empty string record".into()))?;
    let body = &rec[op.w..];
    let size = if double { 8 } else { 4 };
    if !body.len().is_multiple_of(size) {
        return Err(err(format!(
            "string of {} bytes is not a whole number of {size}-byte values",
            body.len()
        )));
    }
    let n = body.len() / size;
    let first = usize::try_from(row - 1).map_err(|_| err(format!("start row {row}")))?;
    if first + n > m.nrows {
        return Err(err(format!(
            "rows {row}..{} beyond the {} rows of the trailer",
            first + n,
            m.nrows
        )));
    }
    for k in 0..n {
        let x = if double {
            op.real64_at(body, 8 * k)
        } else {
            op.real32(body, k).map(f64::from)
        }
        .ok_or_else(|| err("short string record".into()))?;
        if !x.is_finite() {
            return Err(err(format!("row {}: {x} is not finite", first + k + 1)));
        }
        m.values[j * m.nrows + first + k] = x;
    }
    Ok(())
}

/// MPFACS (or NX 8's INTMOD) -> the participation factors of the subcase with eigenvectors;
/// RBMASSS -> the rigid mass matrix when the file has no OGPWG (docs/nastran.md sections d, g.9).
pub(super) fn meffmass(res: &mut NastranResults) -> Result<()> {
    if res.gpwg.is_none() {
        if let Some(rb) = res
            .matrix("RBMASSS")
            .filter(|m| m.nrows == 6 && m.ncols == 6)
        {
            let mo = Matrix6::from_fn(|i, j| rb.at(i, j));
            res.gpwg = Some(GridPointWeight {
                reference_grid: 0,
                mo,
                wtmass_applied: true,
            });
            res.notes.push(
                "rigid mass matrix from the MEFFMASS matrix RBMASSS (no OGPWG in the file)".into(),
            );
        }
    }
    // MPFACS (MSC, Simcenter): 6 x modes. INTMOD (NX 8, e.g. FEMAP's
    // modal_example.op2): modes x 6, the same Gamma = phi^T M D / m_gen in
    // the solver's (WTMASS-scaled) mass unit; its companion MEFF holds
    // Gamma^2 m_gen / WTMASS (effective weights, no sign), which cannot give
    // the factors' signs and so is not used for them.
    let (name, factors) = if let Some(mp) = res.matrix("MPFACS") {
        if mp.nrows != 6 {
            return Err(Error::parse(
                &res.path,
                "MPFACS",
                format!("{} rows, expected 6 (T1 T2 T3 R1 R2 R3)", mp.nrows),
            ));
        }
        let f: Vec<[f64; 6]> = (0..mp.ncols)
            .map(|j| std::array::from_fn(|i| mp.at(i, j)))
            .collect();
        ("MPFACS", f)
    } else if let Some(im) = res.matrix("INTMOD") {
        if im.ncols != 6 {
            return Err(Error::parse(
                &res.path,
                "INTMOD",
                format!(
                    "{} columns, expected 6 (T1 T2 T3 R1 R2 R3; one row per mode)",
                    im.ncols
                ),
            ));
        }
        let f: Vec<[f64; 6]> = (0..im.nrows)
            .map(|k| std::array::from_fn(|a| im.at(k, a)))
            .collect();
        ("INTMOD", f)
    } else {
        return Ok(());
    };
    // One column (MPFACS) / row (INTMOD) per mode, in LAMA order.
    let lama: Vec<u32> = res
        .subcases
        .iter()
        .flat_map(|s| s.eigenvalues.iter().map(|r| r.mode))
        .collect();
    let modes: Vec<u32> = if lama.len() == factors.len() {
        lama
    } else {
        (1..=factors.len() as u32).collect()
    };
    let table = ParticipationTable {
        reference_grid: None,
        modes,
        factors,
    };
    let with_vectors: Vec<usize> = (0..res.subcases.len())
        .filter(|&i| !res.subcases[i].vectors.is_empty())
        .collect();
    let i = with_vectors.first().copied().unwrap_or(0);
    if with_vectors.len() > 1 {
        let id = res.subcases[i].id;
        res.notes.push(format!(
            "{name} carries no subcase id: attributed to subcase {id}, the first with eigenvectors"
        ));
    }
    if res.subcases.is_empty() {
        res.subcase_mut(1);
    }
    if name == "INTMOD" {
        res.notes.push(
            "participation factors from the NX matrix INTMOD (MEFF, its effective weights, is unsigned)"
                .into(),
        );
    }
    res.subcases[i].participation = Some(table);
    Ok(())
}
