//! The dense reference evaluation of the equations of motion: `Q(theta)`
//! and `dQ/dtheta` as (m + r) square matrices and the general small system
//! `(I + Sigma G) z = Sigma W^T b`. It allocates and is O((m + r)^3) per call;
//! the simulation uses [`Dynamics::accelerations`] (kernel.rs) and keeps this
//! as the test oracle and for samples (momentum, drive torques).
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3};

use super::la::solve_small;
use super::{app_blocks, AppBlocks, AppDyn, Dynamics, Equations, Evaluation};
use crate::error::{Error, Result};
use crate::model::HingeKind;

impl Dynamics {
    /// Add one appendage's blocks to `Q` (or, with `deriv`, to `dQ/dtheta_i`).
    fn add_app(&self, Q: &mut DMatrix<f64>, a: &AppDyn, C: &Matrix3<f64>, deriv: bool) {
        let AppBlocks {
            GRG,
            GR,
            GR_e,
            R,
            RT_e,
            GX,
            X,
        } = app_blocks(a, C, deriv);
        add6(Q, 0, 0, &GRG);
        if let Some(j) = a.hinge {
            let v = GR_e;
            for i in 0..6 {
                Q[(i, j)] += v[i];
                Q[(j, i)] += v[i];
            }
            if !deriv {
                Q[(j, j)] += a.hJh;
            }
        }
        if let Some((b, _)) = &a.beta {
            add6_sym(Q, 0, *b, &GR);
            add6(Q, *b, *b, &R);
            if let Some(j) = a.hinge {
                let v = RT_e;
                for i in 0..6 {
                    Q[(j, b + i)] += v[i];
                    Q[(b + i, j)] += v[i];
                }
            }
        }
        if let Some((al, _, _)) = &a.alpha {
            add6_sym(Q, 0, *al, &GX);
            if let (Some(j), false) = (a.hinge, deriv) {
                for i in 0..3 {
                    Q[(j, al + 3 + i)] += a.h[i];
                    Q[(al + 3 + i, j)] += a.h[i];
                }
            }
            if let Some((b, _)) = &a.beta {
                add6_sym(Q, *b, *al, &X);
            }
        }
    }
    /// `Q(theta)` ((m + r) square) at hinge angles `theta` (one per appendage).
    pub fn q_matrix(&self, Cs: &[Matrix3<f64>]) -> DMatrix<f64> {
        let r = self.G.nrows();
        let mut Q = DMatrix::zeros(r, r);
        add6(&mut Q, 0, 0, &self.R0);
        if let Some((o, _)) = &self.p0 {
            add6_sym(&mut Q, 0, *o, &Matrix6::identity());
        }
        for (a, C) in self.apps.iter().zip(Cs) {
            self.add_app(&mut Q, a, C, false);
        }
        Q
    }

    /// The dense mass matrix `M = I + W Sigma W^T` (for tests and linear
    /// checks; the simulation never forms it).
    pub fn mass_matrix(&self, theta: &[f64]) -> DMatrix<f64> {
        let Cs = self.rotations(theta);
        let mut S = self.q_matrix(&Cs);
        for i in 0..self.m {
            S[(i, i)] -= 1.0;
        }
        let n = self.n;
        let mut M = DMatrix::identity(n, n);
        let r = S.nrows();
        let mut col = DVector::zeros(n);
        let mut xi = DVector::zeros(r);
        for j in 0..n {
            let mut e = DVector::zeros(n);
            e[j] = 1.0;
            self.apply_Wt(&e, &mut xi);
            let z = &S * &xi;
            col.fill(0.0);
            self.apply_W(&z, &mut col);
            for i in 0..n {
                M[(i, j)] += col[i];
            }
        }
        M
    }

    /// Evaluate the equations: given the hinge angles (per appendage), the
    /// elastic coordinates' restoring force already folded into `f`
    /// (generalised forces per nu index, including `-K q - D nu` and inputs),
    /// `nu`, and the accelerations of the driven hinges `(nu index, thetaddot)`,
    /// return `nudot`, the momentum and the drive torques.
    pub fn evaluate(
        &self,
        theta: &[f64],
        nu: &DVector<f64>,
        f: &DVector<f64>,
        driven: &[(usize, f64)],
    ) -> Result<Evaluation> {
        let n = self.n;
        let m = self.m;
        let r = self.G.nrows();
        let Cs = self.rotations(theta);
        let Q = self.q_matrix(&Cs);
        let Sigma = self.sigma(&Q);
        let mut xi = DVector::zeros(r);
        self.apply_Wt(nu, &mut xi);
        // momentum pi = nu + W Sigma xi
        let mut pi = nu.clone();
        self.apply_W(&(&Sigma * &xi), &mut pi);
        let kinetic = 0.5 * nu.dot(&pi);
        let mut f = f.clone();
        let v = Vector3::new(nu[0], nu[1], nu[2]);
        let w = Vector3::new(nu[3], nu[4], nu[5]);
        let p = Vector3::new(pi[0], pi[1], pi[2]);
        let h = Vector3::new(pi[3], pi[4], pi[5]);
        match self.equations {
            Equations::Full => {
                let fv = w.cross(&p);
                let fw = w.cross(&h) + v.cross(&p);
                for i in 0..3 {
                    f[i] -= fv[i];
                    f[3 + i] -= fw[i];
                }
                // -Mdot nu + dT/dtheta
                let mut mdot_xi = DVector::zeros(r);
                for (i, a) in self.apps.iter().enumerate() {
                    let Some(j) = a.hinge else { continue };
                    let mut dQ = DMatrix::zeros(r, r);
                    self.add_app(&mut dQ, a, &Cs[i], true);
                    let dq_xi = &dQ * &xi;
                    mdot_xi.axpy(nu[j], &dq_xi, 1.0);
                    f[j] += 0.5 * xi.dot(&dq_xi);
                }
                let mut md = DVector::zeros(n);
                self.apply_W(&mdot_xi, &mut md);
                f -= md;
            }
            Equations::Paper => {
                let Is = Q.fixed_view::<3, 3>(3, 3).into_owned();
                let fw = w.cross(&(Is * w));
                for i in 0..3 {
                    f[3 + i] -= fw[i];
                }
            }
        }
        // known accelerations of driven hinges
        let mut a_known = DVector::zeros(n);
        for &(j, acc) in driven {
            a_known[j] = acc;
        }
        let mut b = f.clone();
        if !driven.is_empty() {
            let ma = self.mul_M(&Sigma, &a_known);
            b -= ma;
            for &(j, _) in driven {
                b[j] = 0.0;
            }
        }
        let mut wtb = DVector::zeros(r);
        self.apply_Wt(&b, &mut wtb);
        let mut x;
        if self.apps.iter().all(|a| a.beta.is_none()) {
            // Sigma_gg = 0: the modal block of M is the identity; Schur
            // complement on rho: (Q_rr - S_rg G_gg S_gr) x_r = b_r - S_rg W_e^T b_e,
            // x_e = b_e - W_e S_gr x_r.
            let rg = r - m;
            let Srg = Sigma.view((0, m), (m, rg));
            let Ggg = self.G.view((m, m), (rg, rg));
            let mut S: DMatrix<f64> = Q.view((0, 0), (m, m)) - Srg * (Ggg * Srg.transpose());
            let mut rhs: DVector<f64> = wtb.rows(0, m) - Srg * wtb.rows(m, rg);
            for &(j, _) in driven {
                S.row_mut(j).fill(0.0);
                S.column_mut(j).fill(0.0);
                S[(j, j)] = 1.0;
                rhs[j] = 0.0;
            }
            let xr = solve_small(S, rhs).ok_or_else(|| {
                Error::numerical("equations of motion", "the mass matrix became singular")
            })?;
            let mut z = DVector::zeros(r);
            z.rows_mut(m, rg).copy_from(&(Srg.transpose() * &xr));
            x = b;
            x.rows_mut(0, m).copy_from(&xr);
            self.apply_W(&(-z), &mut x);
        } else {
            // general: (I + Sigma G_u) z = Sigma W^T b, x = b - W z
            let mut Gu = self.G.clone();
            for &(j, _) in driven {
                Gu[(j, j)] -= 1.0;
            }
            let rhs = &Sigma * wtb;
            let mut S = &Sigma * &Gu;
            for i in 0..r {
                S[(i, i)] += 1.0;
            }
            let z = solve_small(S, rhs).ok_or_else(|| {
                Error::numerical("equations of motion", "the mass matrix became singular")
            })?;
            x = b;
            self.apply_W(&(-z), &mut x);
        }
        for &(j, acc) in driven {
            x[j] = acc;
        }
        let drive_torque = self.drive_torques(&Sigma, &x, f.as_slice(), driven);
        Ok(Evaluation {
            nudot: x,
            momentum: pi,
            drive_torque,
            kinetic,
        })
    }

    /// The rest of an [`Evaluation`] from accelerations `nudot` solved
    /// elsewhere (the fast kernel, [`Dynamics::accelerations`]): the momentum
    /// `pi = M nu`, the kinetic energy `T = 1/2 nu^T pi`, J, and the drive
    /// torques `(M nudot)_j - f_j`, N m, with `f` the total generalised force
    /// the kernel leaves in its `f` (gyroscopic and `dT/dtheta` terms added).
    /// Products with `M` only (O((m + r)^2 + n r)), no factorisation: a log
    /// sample's cost.
    pub fn evaluation_of(
        &self,
        theta: &[f64],
        nu: &DVector<f64>,
        nudot: DVector<f64>,
        f: &[f64],
        driven: &[(usize, f64)],
    ) -> Evaluation {
        let Sigma = self.sigma(&self.q_matrix(&self.rotations(theta)));
        let momentum = self.mul_M(&Sigma, nu);
        let kinetic = 0.5 * nu.dot(&momentum);
        let drive_torque = self.drive_torques(&Sigma, &nudot, f, driven);
        Evaluation {
            nudot,
            momentum,
            drive_torque,
            kinetic,
        }
    }

    /// `Sigma = Q - diag(I_m, 0)`: `M = I + W Sigma W^T`.
    fn sigma(&self, Q: &DMatrix<f64>) -> DMatrix<f64> {
        let mut Sigma = Q.clone();
        for i in 0..self.m {
            Sigma[(i, i)] -= 1.0;
        }
        Sigma
    }

    /// The drive torque of each driven hinge, N m (0 for the others, in
    /// appendage order): `(M x)_j - f_j` at accelerations `x` under the
    /// total generalised force `f`.
    fn drive_torques(
        &self,
        Sigma: &DMatrix<f64>,
        x: &DVector<f64>,
        f: &[f64],
        driven: &[(usize, f64)],
    ) -> Vec<f64> {
        let mut drive_torque = vec![0.0; self.apps.len()];
        if !driven.is_empty() {
            let mx = self.mul_M(Sigma, x);
            for (i, a) in self.apps.iter().enumerate() {
                if let (Some(j), HingeKind::Driven) = (a.hinge, a.kind) {
                    drive_torque[i] = mx[j] - f[j];
                }
            }
        }
        drive_torque
    }

    fn mul_M(&self, Sigma: &DMatrix<f64>, x: &DVector<f64>) -> DVector<f64> {
        let mut xi = DVector::zeros(Sigma.nrows());
        self.apply_Wt(x, &mut xi);
        let mut out = x.clone();
        self.apply_W(&(Sigma * xi), &mut out);
        out
    }
}

fn add6(Q: &mut DMatrix<f64>, r0: usize, c0: usize, B: &Matrix6<f64>) {
    for i in 0..6 {
        for j in 0..6 {
            Q[(r0 + i, c0 + j)] += B[(i, j)];
        }
    }
}

/// `Q[r0.., c0..] += B` and the transpose block.
fn add6_sym(Q: &mut DMatrix<f64>, r0: usize, c0: usize, B: &Matrix6<f64>) {
    for i in 0..6 {
        for j in 0..6 {
            Q[(r0 + i, c0 + j)] += B[(i, j)];
            Q[(c0 + j, r0 + i)] += B[(i, j)];
        }
    }
}
