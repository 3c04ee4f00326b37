//! The paper's MPC (§III-D) on world-frame velocity commands, solved as a QP by Clarabel.
//!
//! Model: A = I, B = Δ_m I, so over a horizon N the predictions are X = S^x x_k + S^u U with
//! S^x = [I … I]ᵀ and S^u block lower-triangular with blocks Δ_m I. The MPC step
//! Δ_m = `mpc_step` control periods (the paper has Δ_m = Δ): the QP is solved every Δ_m and the
//! command ramps linearly from the last one to u_0 over that step. A coarser Δ_m lets a small
//! QP see far enough ahead (N·Δ_m) to brake within the acceleration limit, and costs fewer
//! solves. The cost is
//! (X − X^d)ᵀ Q̄ (X − X^d) + (U − U^d)ᵀ R̄ (U − U^d) = Uᵀ H U + 2 qᵀ U + const, with
//! H = S^uᵀ Q̄ S^u + R̄ and q = S^uᵀ Q̄ (S^x x_k − X^d) − R̄ U^d. The constraints are
//! G U ≤ w_k: velocity boxes and bounds |u_i − u_{i−1}| ≤ a·Δ_m on the step-to-step change of
//! command (the acceleration limit; the ramp spreads it evenly over the control periods), whose
//! first row involves the last command sent, u_{−1}. With A = I and no
//! state constraints, E = E^d = 0, so only w's first acceleration rows change with time.
//!
//! H and G are the same at every step, so the solver is built once and only q and the
//! right-hand side are overwritten (Clarabel's data updates keep the KKT pattern).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::Vector3;

use super::SimError;

/// A horizon-N MPC whose QP structure is built once.
pub(crate) struct Mpc {
    n: usize,
    /// Prediction step Δ_m.
    dt: f64,
    q_w: [f64; 3],
    r_w: [f64; 3],
    vmax: [f64; 3],
    /// Largest change of command over one MPC step, a·Δ_m.
    dumax: [f64; 3],
    solver: DefaultSolver<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    /// QP solves that did not reach `Solved`/`AlmostSolved`.
    pub failures: u64,
    /// Largest violation of G U ≤ w by a returned solution, before clipping.
    pub max_violation: f64,
}

/// Index of u_{i, axis} in U (time-major).
#[inline]
fn idx(i: usize, a: usize) -> usize {
    3 * i + a
}

impl Mpc {
    /// `dt` is the MPC step Δ_m.
    pub(crate) fn new(
        horizon: usize,
        dt: f64,
        q_w: [f64; 3],
        r_w: [f64; 3],
        vmax: [f64; 3],
        amax: [f64; 3],
    ) -> Result<Self, SimError> {
        let n = horizon;
        let nv = 3 * n;
        // P = 2H, upper triangle. H_a[i][l] = Q_a Δ² (N − max(i, l)) + R_a δ_il, no coupling
        // between axes because Q^c and R^c are diagonal.
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        for a in 0..3 {
            for l in 0..n {
                for i in 0..=l {
                    let mut h = q_w[a] * dt * dt * (n - l) as f64;
                    if i == l {
                        h += r_w[a];
                    }
                    pi.push(idx(i, a));
                    pj.push(idx(l, a));
                    pv.push(2.0 * h);
                }
            }
        }
        let p = CscMatrix::new_from_triplets(nv, nv, pi, pj, pv);
        // G: [I; −I; D; −D] with D the first-difference operator (row i: u_i − u_{i−1}).
        let m = 4 * nv;
        let (mut gi, mut gj, mut gv) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..nv {
            gi.push(k);
            gj.push(k);
            gv.push(1.0);
            gi.push(nv + k);
            gj.push(k);
            gv.push(-1.0);
        }
        for i in 0..n {
            for a in 0..3 {
                let r = idx(i, a);
                gi.push(2 * nv + r);
                gj.push(r);
                gv.push(1.0);
                gi.push(3 * nv + r);
                gj.push(r);
                gv.push(-1.0);
                if i > 0 {
                    let rp = idx(i - 1, a);
                    gi.push(2 * nv + r);
                    gj.push(rp);
                    gv.push(-1.0);
                    gi.push(3 * nv + r);
                    gj.push(rp);
                    gv.push(1.0);
                }
            }
        }
        let g = CscMatrix::new_from_triplets(m, nv, gi, gj, gv);
        let dumax = [amax[0] * dt, amax[1] * dt, amax[2] * dt];
        let mut b = vec![0.0; m];
        for i in 0..n {
            for a in 0..3 {
                let r = idx(i, a);
                let du = dumax[a];
                b[r] = vmax[a];
                b[nv + r] = vmax[a];
                b[2 * nv + r] = du;
                b[3 * nv + r] = du;
            }
        }
        let q = vec![0.0; nv];
        let settings = DefaultSettings {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            max_iter: 100,
            // Commands need µm/s, not 1e-8: looser tolerances save interior-point iterations.
            tol_gap_abs: 1e-7,
            tol_gap_rel: 1e-7,
            tol_feas: 1e-7,
            ..DefaultSettings::default()
        };
        let cones = [NonnegativeConeT(m)];
        let solver = DefaultSolver::new(&p, &q, &g, &b, &cones, settings)
            .map_err(|e| SimError::Solver(e.to_string()))?;
        Ok(Self {
            n,
            dt,
            q_w,
            r_w,
            vmax,
            dumax,
            solver,
            q,
            b,
            failures: 0,
            max_violation: 0.0,
        })
    }

    /// The first command of the optimal sequence.
    ///
    /// `x` is the estimated pose, `xd(j)` the desired pose at t_k + jΔ_m (j = 1..=N),
    /// `ud(i)` the feed-forward velocity at t_k + iΔ_m (i = 0..N−1), `u_prev` the last
    /// command sent. The result always satisfies the limits: the solver's tolerance-sized
    /// violations are clipped away, and a failed solve falls back to the nearest feasible
    /// command to `u_prev` (counted in `failures`).
    pub(crate) fn control(
        &mut self,
        x: &Vector3<f64>,
        xd: impl Fn(usize) -> Vector3<f64>,
        ud: impl Fn(usize) -> Vector3<f64>,
        u_prev: &Vector3<f64>,
    ) -> Vector3<f64> {
        let n = self.n;
        let nv = 3 * n;
        // q_i = Σ_{j>i} Q Δ (x − x^d_j) − R u^d_i, accumulated backwards; Clarabel takes 2q.
        let mut acc = Vector3::zeros();
        for i in (0..n).rev() {
            let e = x - xd(i + 1);
            acc += e;
            let u = ud(i);
            for a in 0..3 {
                self.q[idx(i, a)] = 2.0 * (self.q_w[a] * self.dt * acc[a] - self.r_w[a] * u[a]);
            }
        }
        for a in 0..3 {
            self.b[2 * nv + a] = self.dumax[a] + u_prev[a];
            self.b[3 * nv + a] = self.dumax[a] - u_prev[a];
        }
        let ok = self.solver.update_q(&self.q).is_ok() && self.solver.update_b(&self.b).is_ok();
        let mut u = *u_prev;
        if ok {
            self.solver.solve();
            let sol = &self.solver.solution;
            if matches!(
                sol.status,
                SolverStatus::Solved | SolverStatus::AlmostSolved
            ) {
                let x = &sol.x;
                let mut viol: f64 = 0.0;
                for i in 0..n {
                    for a in 0..3 {
                        let v = x[idx(i, a)];
                        let prev = if i == 0 { u_prev[a] } else { x[idx(i - 1, a)] };
                        viol = viol
                            .max(v.abs() - self.vmax[a])
                            .max((v - prev).abs() - self.dumax[a]);
                    }
                }
                self.max_violation = self.max_violation.max(viol);
                if x[..3].iter().all(|v| v.is_finite()) {
                    u = Vector3::new(x[0], x[1], x[2]);
                }
            } else {
                self.failures += 1;
            }
        } else {
            self.failures += 1;
        }
        for a in 0..3 {
            let lo = (u_prev[a] - self.dumax[a]).max(-self.vmax[a]);
            let hi = (u_prev[a] + self.dumax[a]).min(self.vmax[a]);
            u[a] = u[a].clamp(lo, hi);
        }
        u
    }
}
