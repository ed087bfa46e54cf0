//! Small dense linear algebra of the kernel, in place on column-major
//! slices (no allocation) or on nalgebra's small matrices.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector, Matrix6, Vector6};

/// The six rows of `P` stored row by row, each of length `len`.
#[inline(always)]
pub(super) fn rows6(Pr: &[f64], len: usize) -> [&[f64]; 6] {
    let (p0, rest) = Pr.split_at(len);
    let (p1, rest) = rest.split_at(len);
    let (p2, rest) = rest.split_at(len);
    let (p3, rest) = rest.split_at(len);
    let (p4, p5) = rest.split_at(len);
    [p0, p1, p2, p3, p4, &p5[..len]]
}

/// `(P a, P b)` for `P` (6 x `a.len()`) stored column by column, each
/// column padded with zeros to 8: per mode one multiply-add of its column
/// by `a_i` and by `b_i` into eight sums (two 4-lane registers each), no
/// reductions at the end (the row-wise form with four partial sums per row
/// needed twelve, and a scalar remainder: 2.6k of the 14.6k instructions of
/// a DASFA 2.0 right-hand side, against about 1.0k this way).
#[inline(always)]
pub(super) fn project2(Pc: &[[f64; 8]], a: &[f64], b: &[f64]) -> (Vector6<f64>, Vector6<f64>) {
    let len = a.len();
    let (Pc, b) = (&Pc[..len], &b[..len]);
    let mut sa = [0.0f64; 8];
    let mut sb = [0.0f64; 8];
    for ((p, x), y) in Pc.iter().zip(a).zip(b) {
        for l in 0..8 {
            sa[l] += p[l] * x;
            sb[l] += p[l] * y;
        }
    }
    (
        Vector6::from_column_slice(&sa[..6]),
        Vector6::from_column_slice(&sb[..6]),
    )
}

/// `out = f - P^T y` for `P` stored as 6 rows of `out.len()`.
#[inline(always)]
pub(super) fn back2(Pr: &[f64], y: &Vector6<f64>, f: &[f64], out: &mut [f64]) {
    let len = out.len();
    if len == 0 {
        return;
    }
    let f = &f[..len];
    let [p0, p1, p2, p3, p4, p5] = rows6(Pr, len);
    let (y0, y1, y2, y3, y4, y5) = (y[0], y[1], y[2], y[3], y[4], y[5]);
    for i in 0..len {
        out[i] = f[i]
            - (((p0[i] * y0 + p1[i] * y1) + (p2[i] * y2 + p3[i] * y3)) + (p4[i] * y4 + p5[i] * y5));
    }
}

/// `out -= P^T y` for `P` stored as 6 rows of `out.len()`.
#[inline(always)]
pub(super) fn back_acc(Pr: &[f64], y: &Vector6<f64>, out: &mut [f64]) {
    let len = out.len();
    if len == 0 {
        return;
    }
    let [p0, p1, p2, p3, p4, p5] = rows6(Pr, len);
    let (y0, y1, y2, y3, y4, y5) = (y[0], y[1], y[2], y[3], y[4], y[5]);
    for i in 0..len {
        out[i] -=
            ((p0[i] * y0 + p1[i] * y1) + (p2[i] * y2 + p3[i] * y3)) + (p4[i] * y4 + p5[i] * y5);
    }
}

/// Solve `A X = B` in place by LU with partial pivoting: `A` is `n x n`
/// column-major (overwritten by its factors), `B` is `n x nrhs` column-major
/// (overwritten by `X`); `false` when a pivot is zero or not finite.
/// Column slices throughout (no bounds checks in the inner loops, which
/// vectorise at the caller's SIMD level: inlined into the kernel).
#[inline(always)]
pub(super) fn lu_solve(A: &mut [f64], n: usize, B: &mut [f64], nrhs: usize) -> bool {
    let A = &mut A[..n * n];
    let B = &mut B[..n * nrhs];
    for c in 0..n {
        let (left, right) = A.split_at_mut((c + 1) * n);
        let colc = &mut left[c * n..];
        let mut p = c;
        let mut big = colc[c].abs();
        for (i, x) in colc.iter().enumerate().skip(c + 1) {
            if x.abs() > big {
                big = x.abs();
                p = i;
            }
        }
        let d = colc[p];
        if d == 0.0 || !d.is_finite() {
            return false;
        }
        if p != c {
            for col in left.chunks_exact_mut(n).chain(right.chunks_exact_mut(n)) {
                col.swap(p, c);
            }
            for col in B.chunks_exact_mut(n) {
                col.swap(p, c);
            }
        }
        let colc = &mut left[c * n..];
        let r = 1.0 / d;
        for x in &mut colc[c + 1..] {
            *x *= r;
        }
        let l = &colc[c + 1..];
        for col in right.chunks_exact_mut(n).chain(B.chunks_exact_mut(n)) {
            let a = col[c];
            if a != 0.0 {
                for (y, x) in col[c + 1..].iter_mut().zip(l) {
                    *y -= x * a;
                }
            }
        }
    }
    for x in B.chunks_exact_mut(n) {
        for c in (0..n).rev() {
            let colc = &A[c * n..(c + 1) * n];
            let v = x[c] / colc[c];
            x[c] = v;
            for (y, a) in x[..c].iter_mut().zip(&colc[..c]) {
                *y -= a * v;
            }
        }
    }
    true
}

/// `A^-1 B` for a 6 x 6 `A` by Gaussian elimination with partial pivoting
/// (fixed size, unrolled); `None` when a pivot is zero or not finite.
#[inline(always)]
pub(super) fn solve6(A: &Matrix6<f64>, B: &Matrix6<f64>) -> Option<Matrix6<f64>> {
    // rows of A and B
    let mut a = [[0.0f64; 6]; 6];
    let mut b = [[0.0f64; 6]; 6];
    for i in 0..6 {
        for j in 0..6 {
            a[i][j] = A[(i, j)];
            b[i][j] = B[(i, j)];
        }
    }
    for c in 0..6 {
        let mut p = c;
        let mut big = a[c][c].abs();
        for (i, row) in a.iter().enumerate().skip(c + 1) {
            if row[c].abs() > big {
                big = row[c].abs();
                p = i;
            }
        }
        let d = a[p][c];
        if d == 0.0 || !d.is_finite() {
            return None;
        }
        a.swap(p, c);
        b.swap(p, c);
        let r = 1.0 / d;
        let (ac, bc) = (a[c], b[c]);
        for i in c + 1..6 {
            let l = a[i][c] * r;
            a[i][c] = l;
            for j in c + 1..6 {
                a[i][j] -= l * ac[j];
            }
            for j in 0..6 {
                b[i][j] -= l * bc[j];
            }
        }
    }
    for c in (0..6).rev() {
        let mut x = b[c];
        for k in c + 1..6 {
            let l = a[c][k];
            for j in 0..6 {
                x[j] -= l * b[k][j];
            }
        }
        let r = 1.0 / a[c][c];
        for v in &mut x {
            *v *= r;
        }
        b[c] = x;
    }
    Some(Matrix6::from_fn(|i, j| b[i][j]))
}

/// Solve `A x = b` in place (`A` SPD, `m x m` column-major, overwritten by
/// its `L D L^T` factors; `inv` gets `1 / D`); `false` when `A` is not
/// positive definite.
#[inline(always)]
pub(super) fn ldlt_solve(A: &mut [f64], b: &mut [f64], inv: &mut [f64], m: usize) -> bool {
    for j in 0..m {
        let (done, rest) = A.split_at_mut(j * m);
        let col = &mut rest[..m];
        // col[i] -= L_ik D_k L_jk over the finished columns k < j
        for k in 0..j {
            let ck = &done[k * m..(k + 1) * m];
            let w = ck[j] * ck[k];
            for i in j..m {
                col[i] -= ck[i] * w;
            }
        }
        let d = col[j];
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let r = 1.0 / d;
        inv[j] = r;
        for x in &mut col[j + 1..m] {
            *x *= r;
        }
    }
    for i in 0..m {
        let s = b[i];
        let ci = &A[i * m..(i + 1) * m];
        for k in i + 1..m {
            b[k] -= ci[k] * s;
        }
    }
    for i in (0..m).rev() {
        let ci = &A[i * m..(i + 1) * m];
        let mut s = b[i] * inv[i];
        for k in i + 1..m {
            s -= ci[k] * b[k];
        }
        b[i] = s;
    }
    true
}

/// [`ldlt_solve`] on the leading 6 x 6 of the `m x m` column-major `A`
/// (read, not overwritten) and `b[0..6]`, with every loop of fixed length
/// (unrolled): the same operations in the same order. (`ldlt_solve` called
/// with `m = 6` on a copy was not unrolled: 840 more instructions per
/// right-hand side of the DASFA 2.0 slew, callgrind.)
#[inline(always)]
pub(super) fn ldlt6_solve(A: &[f64], m: usize, b: &mut [f64]) -> bool {
    // l[c][r]: column c of the lower triangle
    let mut l = [[0.0f64; 6]; 6];
    for (c, lc) in l.iter_mut().enumerate() {
        lc[c..].copy_from_slice(&A[c + c * m..6 + c * m]);
    }
    let mut inv = [0.0f64; 6];
    for j in 0..6 {
        for k in 0..j {
            let lk = l[k];
            let w = lk[j] * lk[k];
            for i in j..6 {
                l[j][i] -= lk[i] * w;
            }
        }
        let d = l[j][j];
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let r = 1.0 / d;
        inv[j] = r;
        for x in &mut l[j][j + 1..] {
            *x *= r;
        }
    }
    let b = &mut b[..6];
    for i in 0..6 {
        let s = b[i];
        for k in i + 1..6 {
            b[k] -= l[i][k] * s;
        }
    }
    for i in (0..6).rev() {
        let mut s = b[i] * inv[i];
        for k in i + 1..6 {
            s -= l[i][k] * b[k];
        }
        b[i] = s;
    }
    true
}

/// Gaussian elimination with partial pivoting on a small dense system.
pub(super) fn solve_small(mut A: DMatrix<f64>, mut b: DVector<f64>) -> Option<DVector<f64>> {
    let n = A.nrows();
    for c in 0..n {
        let mut p = c;
        for i in c + 1..n {
            if A[(i, c)].abs() > A[(p, c)].abs() {
                p = i;
            }
        }
        if A[(p, c)] == 0.0 || !A[(p, c)].is_finite() {
            return None;
        }
        if p != c {
            A.swap_rows(p, c);
            b.swap_rows(p, c);
        }
        let d = A[(c, c)];
        for i in c + 1..n {
            let l = A[(i, c)] / d;
            if l != 0.0 {
                for j in c..n {
                    A[(i, j)] -= l * A[(c, j)];
                }
                b[i] -= l * b[c];
            }
        }
    }
    for c in (0..n).rev() {
        let mut s = b[c];
        for j in c + 1..n {
            s -= A[(c, j)] * b[j];
        }
        b[c] = s / A[(c, c)];
    }
    Some(b)
}

/// `a . b` over `a.len()` entries with four partial sums (the loop
/// vectorises).
#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let b = &b[..a.len()];
    let mut s = [0.0; 4];
    let (ac, ar) = a.split_at(a.len() / 4 * 4);
    let (bc, br) = b.split_at(ac.len());
    for (x, y) in ac.chunks_exact(4).zip(bc.chunks_exact(4)) {
        for k in 0..4 {
            s[k] += x[k] * y[k];
        }
    }
    let mut t = (s[0] + s[1]) + (s[2] + s[3]);
    for (x, y) in ar.iter().zip(br) {
        t += x * y;
    }
    t
}

/// `y = A x` for `A` column-major with `y.len()` rows, a multiple of 8
/// (pad the rows with zeros), and `x.len()` columns: eight rows at a time
/// over all columns, the eight sums kept in registers (independent
/// multiply-adds, no reduction; vectorises at the caller's SIMD level).
#[inline(always)]
pub(crate) fn matvec8(a: &[f64], x: &[f64], y: &mut [f64]) {
    let (m, n) = (y.len(), x.len());
    debug_assert_eq!(m % 8, 0);
    let a = &a[..m * n];
    for (r0, yb) in y.chunks_exact_mut(8).enumerate() {
        let mut acc = [0.0f64; 8];
        for (col, xj) in a.chunks_exact(m).zip(x) {
            let c = &col[8 * r0..8 * r0 + 8];
            for l in 0..8 {
                acc[l] += c[l] * xj;
            }
        }
        yb.copy_from_slice(&acc);
    }
}

/// The Cholesky factor `L` (`A = L L^T`) of a dense SPD matrix, its rows
/// stored contiguously (row `i` holds `L_i0 .. L_ii`), and the matrix's
/// inverse from it; the inner loops are contiguous dot products and row
/// updates.
#[derive(Debug, Clone, Default)]
pub(crate) struct Cholesky {
    n: usize,
    /// `L` row-major, `n x n` (the upper triangle unused).
    l: Vec<f64>,
    /// `1 / L_ii`.
    inv_diag: Vec<f64>,
}

/// A Cholesky factorisation `A = L L^T` of an SPD matrix and its
/// substitutions, of a size known at run time ([`Cholesky`]) or fixed at
/// compile time ([`CholN`]), so that one kernel routine serves both.
pub(crate) trait SpdFactor {
    /// The size when it is fixed at compile time, else 0.
    const SIZE: usize;
    /// The size to factor: [`SpdFactor::SIZE`] when fixed (a constant where
    /// this is inlined), else `n`.
    #[inline(always)]
    fn size(n: usize) -> usize {
        if Self::SIZE == 0 {
            n
        } else {
            Self::SIZE
        }
    }
    /// Factor `A` (`n x n` column-major, symmetric; its upper triangle is
    /// read: `A_ji`, `j <= i`, at `a[i n + j]`); `false` when `A` is not
    /// positive definite.
    fn factor(&mut self, a: &[f64], n: usize) -> bool;
    /// `x = L^-1 x` (`x` of `n` entries, the factored size).
    fn forward(&self, x: &mut [f64]);
    /// `x = L^-T x` (`x` of `n` entries, the factored size).
    fn backward(&self, x: &mut [f64]);
    /// `Y = L^-1 Y` for `Y` of `n` rows (the factored size) and `4 nl`
    /// columns stored by blocks of four columns: block `l` (columns `4 l ..
    /// 4 l + 4`) holds the `n` rows' lanes at `Y[l n ..]`; the substitution
    /// runs on the lanes of a block.
    fn forward_rows(&self, Y: &mut [[f64; 4]], n: usize, nl: usize);
}

impl SpdFactor for Cholesky {
    const SIZE: usize = 0;

    #[inline(always)]
    fn factor(&mut self, a: &[f64], n: usize) -> bool {
        self.n = n;
        self.l.resize(n * n, 0.0);
        self.inv_diag.resize(n, 0.0);
        // slices of exact length: with `n` known where this is inlined,
        // the loops below have fixed bounds and no checks
        let (a, l, inv) = (&a[..n * n], &mut self.l[..n * n], &mut self.inv_diag[..n]);
        for i in 0..n {
            let (done, rest) = l.split_at_mut(i * n);
            let li = &mut rest[..n];
            for j in 0..=i {
                // A is symmetric: A_ij = A_ji, column i at a[i n ..]
                let lj: &[f64] = if j < i {
                    &done[j * n..j * n + j]
                } else {
                    &li[..j]
                };
                let s = a[i * n + j] - dot(&li[..j], lj);
                if j < i {
                    li[j] = s * inv[j];
                } else {
                    if s <= 0.0 || !s.is_finite() {
                        return false;
                    }
                    let d = s.sqrt();
                    li[i] = d;
                    inv[i] = 1.0 / d;
                }
            }
        }
        true
    }

    #[inline(always)]
    fn forward(&self, x: &mut [f64]) {
        let n = x.len();
        debug_assert_eq!(n, self.n);
        let (l, inv) = (&self.l[..n * n], &self.inv_diag[..n]);
        for i in 0..n {
            let s = x[i] - dot(&l[i * n..i * n + i], &x[..i]);
            x[i] = s * inv[i];
        }
    }

    #[inline(always)]
    fn backward(&self, x: &mut [f64]) {
        let n = x.len();
        debug_assert_eq!(n, self.n);
        let (l, inv) = (&self.l[..n * n], &self.inv_diag[..n]);
        for i in (0..n).rev() {
            let v = x[i] * inv[i];
            x[i] = v;
            for (xk, l) in x[..i].iter_mut().zip(&l[i * n..i * n + i]) {
                *xk -= l * v;
            }
        }
    }

    #[inline(always)]
    fn forward_rows(&self, Y: &mut [[f64; 4]], n: usize, nl: usize) {
        debug_assert_eq!(n, self.n);
        let (l, inv) = (&self.l[..n * n], &self.inv_diag[..n]);
        for blk in Y[..n * nl].chunks_exact_mut(n) {
            for i in 0..n {
                let (done, rest) = blk.split_at_mut(i);
                let mut acc = rest[0];
                for (lik, w) in l[i * n..i * n + i].iter().zip(&*done) {
                    for (a, x) in acc.iter_mut().zip(w) {
                        *a -= lik * x;
                    }
                }
                rest[0] = acc.map(|a| a * inv[i]);
            }
        }
    }
}

impl Cholesky {
    /// The smallest diagonal entry of `L`.
    pub(crate) fn min_pivot(&self) -> f64 {
        self.inv_diag
            .iter()
            .fold(f64::INFINITY, |a, r| a.min(1.0 / r))
    }

    /// `A^-1` (`n x n`, symmetric) into `inv`, its columns `ld >= n` apart
    /// (rows `n..ld` of each set to zero: the padding of [`matvec8`]), with
    /// `work` (`n x n`) for `L^-1`: for repeated solves as one
    /// matrix-vector product instead of two chains of substitutions.
    #[inline(always)]
    pub(crate) fn inverse(&self, inv: &mut [f64], ld: usize, work: &mut [f64]) {
        let n = self.n;
        let (inv, li) = (&mut inv[..ld * n], &mut work[..n * n]);
        // L^-1 row by row: row i = (e_i - sum_k<i L_ik row_k) / L_ii
        li.fill(0.0);
        for i in 0..n {
            let (done, rest) = li.split_at_mut(i * n);
            let row = &mut rest[..i + 1];
            row[i] = 1.0;
            for (k, l) in self.l[i * n..i * n + i].iter().enumerate() {
                for (r, x) in row[..k + 1].iter_mut().zip(&done[k * n..k * n + k + 1]) {
                    *r -= l * x;
                }
            }
            let d = self.inv_diag[i];
            for r in row.iter_mut() {
                *r *= d;
            }
        }
        // A^-1 = L^-T L^-1 = sum_k row_k^T row_k (row k of L^-1 is zero
        // beyond k)
        inv.fill(0.0);
        for k in 0..n {
            let row = &li[k * n..k * n + k + 1];
            for (a, ra) in row.iter().enumerate() {
                for (o, rb) in inv[a * ld..a * ld + k + 1].iter_mut().zip(row) {
                    *o += ra * rb;
                }
            }
        }
    }
}

/// The Cholesky factor of an `N x N` SPD matrix by columns (`l[c][r]`,
/// rows `r >= c`), every loop of fixed length: unrolled where it is inlined
/// (the runtime-sized [`Cholesky`] with `n = 6` was not: 1 400 instructions
/// per factorisation, against about 360 with `N = 6`). The kernel uses
/// `N = 6` (one turning appendage on the body); the tests check 6 and 12.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CholN<const N: usize> {
    l: [[f64; N]; N],
    /// `1 / L_ii`.
    inv_diag: [f64; N],
}

impl<const N: usize> Default for CholN<N> {
    fn default() -> Self {
        CholN {
            l: [[0.0; N]; N],
            inv_diag: [0.0; N],
        }
    }
}

impl<const N: usize> SpdFactor for CholN<N> {
    const SIZE: usize = N;

    #[inline(always)]
    fn factor(&mut self, a: &[f64], n: usize) -> bool {
        debug_assert_eq!(n, N);
        let (a, l) = (&a[..N * N], &mut self.l);
        for (c, lc) in l.iter_mut().enumerate() {
            for r in c..N {
                lc[r] = a[N * r + c];
            }
        }
        for j in 0..N {
            for k in 0..j {
                let lk = l[k];
                let w = lk[j];
                for i in j..N {
                    l[j][i] -= lk[i] * w;
                }
            }
            let s = l[j][j];
            if s <= 0.0 || !s.is_finite() {
                return false;
            }
            let d = s.sqrt();
            let r = 1.0 / d;
            self.inv_diag[j] = r;
            l[j][j] = d;
            for x in &mut l[j][j + 1..] {
                *x *= r;
            }
        }
        true
    }

    #[inline(always)]
    fn forward(&self, x: &mut [f64]) {
        let x = &mut x[..N];
        for j in 0..N {
            let v = x[j] * self.inv_diag[j];
            x[j] = v;
            for (xi, lij) in x[j + 1..].iter_mut().zip(&self.l[j][j + 1..]) {
                *xi -= lij * v;
            }
        }
    }

    #[inline(always)]
    fn backward(&self, x: &mut [f64]) {
        let x = &mut x[..N];
        for i in (0..N).rev() {
            let mut s = x[i];
            for (lki, xk) in self.l[i][i + 1..].iter().zip(&x[i + 1..]) {
                s -= lki * xk;
            }
            x[i] = s * self.inv_diag[i];
        }
    }

    #[inline(always)]
    fn forward_rows(&self, Y: &mut [[f64; 4]], n: usize, nl: usize) {
        debug_assert_eq!(n, N);
        for blk in Y[..N * nl].chunks_exact_mut(N) {
            // the block's lanes in registers
            let mut v: [[f64; 4]; N] = std::array::from_fn(|i| blk[i]);
            for j in 0..N {
                let d = self.inv_diag[j];
                let vj = v[j].map(|x| x * d);
                v[j] = vj;
                for (vi, lij) in v[j + 1..].iter_mut().zip(&self.l[j][j + 1..]) {
                    for (a, w) in vi.iter_mut().zip(vj) {
                        *a -= lij * w;
                    }
                }
            }
            blk.copy_from_slice(&v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rnd(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// LU and LDL^T solves reproduce a known solution of seeded random
    /// systems at several sizes to `c n eps cond`-sized tolerances.
    #[test]
    fn small_solves_recover_known_solutions() {
        let mut seed = 7;
        for n in [1usize, 3, 7, 12, 24] {
            // SPD: A = B B^T + n I; general: A = B + n I
            let B: Vec<f64> = (0..n * n).map(|_| rnd(&mut seed)).collect();
            let mut spd = vec![0.0; n * n];
            let mut gen = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    let s: f64 = (0..n).map(|k| B[i + k * n] * B[j + k * n]).sum();
                    spd[i + j * n] = s + if i == j { n as f64 } else { 0.0 };
                    gen[i + j * n] = B[i + j * n] + if i == j { n as f64 } else { 0.0 };
                }
            }
            let x: Vec<f64> = (0..2 * n).map(|_| rnd(&mut seed)).collect();
            let mul = |A: &[f64], x: &[f64]| -> Vec<f64> {
                (0..n)
                    .map(|i| (0..n).map(|k| A[i + k * n] * x[k]).sum())
                    .collect()
            };
            let tol = 100.0 * n as f64 * f64::EPSILON;
            let mut b = mul(&spd, &x[..n]);
            let mut inv = vec![0.0; n];
            assert!(ldlt_solve(&mut spd.clone(), &mut b, &mut inv, n));
            let e = b
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(e < tol, "ldlt n {n}: {e:e}");
            let mut rhs = mul(&gen, &x[..n]);
            rhs.extend(mul(&gen, &x[n..]));
            assert!(lu_solve(&mut gen.clone(), n, &mut rhs, 2));
            let e = rhs
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(e < tol, "lu n {n}: {e:e}");
        }
        assert!(!lu_solve(&mut [0.0; 4], 2, &mut [1.0, 1.0], 1));
        // the fixed 6 x 6 solve: a known X from A X with pivoting needed
        let A = Matrix6::from_fn(|i, j| rnd(&mut seed) + if (i + 1) % 6 == j { 3.0 } else { 0.0 });
        let X = Matrix6::from_fn(|_, _| rnd(&mut seed));
        let e = (solve6(&A, &(A * X)).unwrap() - X).abs().max();
        assert!(e < 1e-13, "solve6: {e:e}");
        assert!(solve6(&Matrix6::zeros(), &X).is_none());
    }

    /// The inverse from the row-major Cholesky factor reproduces a known
    /// solution of seeded random SPD systems (`A = B B^T + n I`); an
    /// indefinite matrix is refused.
    #[test]
    fn cholesky_inverse_solves_spd_systems() {
        let mut seed = 7u64;
        for n in [1usize, 3, 6, 13, 39, 64] {
            let B = DMatrix::from_fn(n, n, |_, _| rnd(&mut seed));
            let A = &B * B.transpose() + DMatrix::identity(n, n) * n as f64;
            let x = DVector::from_fn(n, |_, _| rnd(&mut seed));
            let b = &A * &x;
            let mut c = Cholesky::default();
            assert!(c.factor(A.as_slice(), n));
            let (mut inv, mut work) = (vec![0.0; n * n], vec![0.0; n * n]);
            c.inverse(&mut inv, n, &mut work);
            let inv = DMatrix::from_column_slice(n, n, &inv);
            let err = (&inv * &b - &x).amax();
            assert!(err <= 1e-13, "n = {n}: |A^-1 A x - x| = {err:e}");
            let err = (&A * &inv - DMatrix::identity(n, n)).amax();
            assert!(err <= 1e-13, "n = {n}: |A A^-1 - I| = {err:e}");
            // A with its rows padded to a multiple of 8
            let ld = n.div_ceil(8) * 8;
            let mut ap = vec![0.0; ld * n];
            for j in 0..n {
                ap[j * ld..j * ld + n].copy_from_slice(A.column(j).as_slice());
            }
            let mut y = vec![0.0; ld];
            matvec8(&ap, x.as_slice(), &mut y);
            assert!((DVector::from_column_slice(&y[..n]) - &b).amax() <= 1e-13 * b.amax());
            assert!(y[n..].iter().all(|v| *v == 0.0));
            assert!((dot(x.as_slice(), x.as_slice()) - x.norm_squared()).abs() <= 1e-13 * n as f64);
            // the substitutions: L^-T L^-1 b = x, and L^-1 on rows of lanes
            // (two right sides, b and x, in the lanes of each row) as on vectors
            let mut z = b.as_slice().to_vec();
            c.forward(&mut z);
            let w = z.clone();
            c.backward(&mut z);
            let err = (DVector::from_column_slice(&z) - &x).amax();
            assert!(err <= 1e-13, "n = {n}: |L^-T L^-1 A x - x| = {err:e}");
            let mut rows: Vec<[f64; 4]> = (0..n).map(|i| [b[i], x[i], 0.0, 0.0]).collect();
            c.forward_rows(&mut rows, n, 1);
            let mut wx = x.as_slice().to_vec();
            c.forward(&mut wx);
            for i in 0..n {
                let e = (rows[i][0] - w[i]).abs();
                assert!(
                    e <= 1e-14 * w[i].abs().max(1.0),
                    "n = {n}: forward_rows, row {i}"
                );
                assert!((rows[i][1] - wx[i]).abs() <= 1e-14 * wx[i].abs().max(1.0));
            }
            let lmin = (0..n)
                .map(|i| A[(i, i)])
                .fold(f64::INFINITY, f64::min)
                .sqrt();
            assert!(c.min_pivot() > 0.0 && c.min_pivot() <= lmin * (1.0 + 1e-14));
        }
        let mut c = Cholesky::default();
        assert!(!c.factor(&[1.0, 2.0, 2.0, 1.0], 2));
    }

    /// The fixed-size Cholesky factorisation and substitutions (`N` = 6,
    /// the kernel's size, and 12) give the runtime-sized ones' results (to
    /// rounding) on seeded random SPD matrices, and a solution known in
    /// advance; an indefinite matrix is refused.
    #[test]
    fn fixed_cholesky_matches_the_general_one() {
        check_fixed::<6>();
        check_fixed::<12>();
    }

    fn check_fixed<const N: usize>() {
        let mut seed = 11u64;
        let close = |u: &[f64], v: &[f64], what: &str| {
            for (p, q) in u.iter().zip(v) {
                assert!(
                    (p - q).abs() <= 1e-12 * p.abs().max(1.0),
                    "N = {N}, {what}: {p} vs {q}"
                );
            }
        };
        for _ in 0..20 {
            let B = DMatrix::from_fn(N, N, |_, _| rnd(&mut seed));
            let A = &B * B.transpose() + DMatrix::identity(N, N) * 0.1;
            let x = DVector::from_fn(N, |_, _| rnd(&mut seed));
            let b = &A * &x;
            let (mut c, mut cf) = (Cholesky::default(), CholN::<N>::default());
            assert!(c.factor(A.as_slice(), N) && cf.factor(A.as_slice(), N));
            let (mut z, mut zf) = (b.as_slice().to_vec(), b.as_slice().to_vec());
            c.forward(&mut z);
            cf.forward(&mut zf);
            close(&z, &zf, "forward");
            let rows: Vec<[f64; 4]> = (0..N).map(|i| [b[i], x[i], 1.0, 0.0]).collect();
            let rows2: Vec<[f64; 4]> = (0..N).map(|i| [x[i], 0.0, 0.0, b[i]]).collect();
            // two blocks of four columns: each as the vector substitution
            let mut two: Vec<[f64; 4]> = rows.iter().chain(&rows2).copied().collect();
            let mut gen = two.clone();
            cf.forward_rows(&mut two, N, 2);
            c.forward_rows(&mut gen, N, 2);
            for (k, (p, q)) in two.iter().zip(&gen).enumerate() {
                close(p, q, "forward_rows");
                let (blk, i) = (k / N, k % N);
                for lane in 0..4 {
                    let mut col: Vec<f64> = (0..N).map(|r| [&rows, &rows2][blk][r][lane]).collect();
                    c.forward(&mut col);
                    close(&[p[lane]], &[col[i]], "forward_rows against forward");
                }
            }
            c.backward(&mut z);
            cf.backward(&mut zf);
            close(&z, &zf, "backward");
            close(&zf, x.as_slice(), "L^-T L^-1 A x = x");
        }
        let mut cf = CholN::<N>::default();
        let mut A = DMatrix::<f64>::identity(N, N);
        A[(N - 1, N - 1)] = -1.0;
        assert!(!cf.factor(A.as_slice(), N));
    }
}
