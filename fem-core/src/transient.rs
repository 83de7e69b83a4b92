//! Transient analysis M ü + C u̇ + K u = f(t) by Newmark-β (average acceleration) and HHT-α.
//!
//! As in OpenSees, no element sees a time step: the integrator combines the assembled K, C and M.
//! The HHT-α method (Hilber, Hughes & Taylor 1977) solves, with α ∈ [0, 1/3],
//!
//! ```text
//! M a₁ + (1 − α)(C v₁ + K u₁) + α (C v₀ + K u₀) = (1 − α) f₁ + α f₀,
//! γ = 1/2 + α,  β = (1 + α)²/4,
//! u₁ = u₀ + Δt v₀ + Δt² [(1/2 − β) a₀ + β a₁],   v₁ = v₀ + Δt [(1 − γ) a₀ + γ a₁];
//! ```
//!
//! α = 0 is the trapezoidal (average-acceleration) Newmark rule, unconditionally stable,
//! second-order and without numerical dissipation; α > 0 damps high frequencies. The effective
//! stiffness K̂ = a₀ M + (1 − α)(a₁ C + K), a₀ = 1/(β Δt²), a₁ = γ/(β Δt), is factored once per
//! step size (sparse Cholesky, symbolic analysis reused). It stays positive definite when some
//! DOFs are massless, provided K is.
//!
//! Constraints are eliminated exactly. Prescribed DOFs move as u_p(t) = ū·h(t) with a
//! [`TimeFunction`] h whose velocity and acceleration are the **analytic** derivatives; they
//! enter the free equations as −(M_fp ü_p + C_fp u̇_p + K_fp u_p).
//!
//! The initial acceleration solves M a₀ = f(0) − C v₀ − K u₀ on the DOFs that carry mass only;
//! massless DOFs start with a₀ = 0 (their acceleration never enters their own equation).
//!
//! ```
//! use fem_core::{Assembler, Dof, DofKind, DofMap, Element, Excitation, Integrator, MassLumping, MatrixKind,
//!     NodeId, TimeFunction, TransientSolver};
//! /// A 1-DOF oscillator: k = 100 N/m, m = 1 kg between node 0 (fixed) and node 1.
//! struct Osc { dofs: [Dof; 2] }
//! impl Element for Osc {
//!     fn dofs(&self) -> &[Dof] { &self.dofs }
//!     fn stiffness_into(&self, k: &mut [f64]) { k.copy_from_slice(&[100.0, -100.0, -100.0, 100.0]) }
//!     fn mass_into(&self, m: &mut [f64], _: MassLumping) { m.copy_from_slice(&[0.0, 0.0, 0.0, 1.0]) }
//! }
//! let e = [Osc { dofs: [Dof::new(NodeId(0), DofKind::Uy), Dof::new(NodeId(1), DofKind::Uy)] }];
//! let map = DofMap::from_elements(&e);
//! let asm = Assembler::try_new(&map, &e).unwrap();
//! let k = asm.assemble(&e, MatrixKind::Stiffness).unwrap();
//! let m = asm.assemble(&e, MatrixKind::Mass(MassLumping::Consistent)).unwrap();
//! let c = asm.assemble(&e, MatrixKind::Damping).unwrap();
//! let mut solver = TransientSolver::try_new(&map, asm.pattern(), &[e[0].dofs[0]], &k, &m, &c,
//!     Integrator::AverageAcceleration, 1e-3).unwrap();
//! // A step force of 1 N: u(t) = (1 − cos ωt)/k, so u(π/ω) = 2/k = 0.02 m.
//! let exc = Excitation { forces: vec![(1, 1.0, TimeFunction::Constant)], prescribed: vec![(0.0, TimeFunction::Constant)] };
//! let mut last = 0.0;
//! solver.run(&exc, &[0.0; 2], &[0.0; 2], std::f64::consts::PI / 10.0, |_, u, _, _| last = u[1]).unwrap();
//! assert!((last - 0.02).abs() < 1e-5);
//! ```

use faer::{Mat, Side};

use crate::assembly::SparsePattern;
use crate::constraints::{ConstraintStrategy, Elimination};
use crate::dof::{Dof, DofMap};
use crate::error::CoreError;
use crate::solve::{CholeskySolver, FactorError, mechanism_rows};

/// The time history h(t) (dimensionless) that multiplies a load or prescribed value.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum TimeFunction {
    /// h = 1 for all t ≥ 0 (a step at t = 0 if the initial state is at rest).
    #[default]
    Constant,
    /// Ramp from 0 to 1 over `ramp` seconds, then hold: h = (1 − cos(π t / T))/2 for 0 ≤ t ≤ T,
    /// 1 after. The half-cosine ramp has a continuous velocity, so the prescribed acceleration is
    /// bounded and given analytically (a linear ramp would need Dirac accelerations at its kinks).
    RampHold {
        /// Ramp duration T, in s (> 0).
        ramp: f64,
    },
    /// h = sin(2π f t + φ).
    Sine {
        /// Frequency f, in Hz.
        frequency: f64,
        /// Phase φ, in rad.
        phase: f64,
    },
}

impl TimeFunction {
    /// h(t), h′(t) (1/s) and h″(t) (1/s²) at time `t` (s).
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        use std::f64::consts::PI;
        match *self {
            TimeFunction::Constant => (1.0, 0.0, 0.0),
            TimeFunction::RampHold { ramp } => {
                if t <= 0.0 {
                    (0.0, 0.0, 0.0)
                } else if t >= ramp {
                    (1.0, 0.0, 0.0)
                } else {
                    let w = PI / ramp;
                    (0.5 * (1.0 - (w * t).cos()), 0.5 * w * (w * t).sin(), 0.5 * w * w * (w * t).cos())
                }
            }
            TimeFunction::Sine { frequency, phase } => {
                let w = 2.0 * PI * frequency;
                let (s, c) = (w * t + phase).sin_cos();
                (s, w * c, -w * w * s)
            }
        }
    }

    /// Checks the parameters; returns a message saying what to fix.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            TimeFunction::Constant => Ok(()),
            TimeFunction::RampHold { ramp } if ramp.is_finite() && ramp > 0.0 => Ok(()),
            TimeFunction::RampHold { ramp } => Err(format!("RampHold ramp = {ramp} s must be finite and > 0")),
            TimeFunction::Sine { frequency, phase } if frequency.is_finite() && phase.is_finite() => Ok(()),
            TimeFunction::Sine { frequency, phase } => {
                Err(format!("Sine frequency = {frequency} Hz and phase = {phase} rad must be finite"))
            }
        }
    }
}

/// Time-varying loads and prescribed motions of a transient analysis.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Excitation {
    /// Nodal forces f_i(t) = F·h(t): (full equation index, amplitude F in N or N·m, h).
    pub forces: Vec<(usize, f64, TimeFunction)>,
    /// One entry per constrained DOF, in the order given to [`TransientSolver::try_new`]:
    /// (amplitude ū in m or rad, h), so that u_p(t) = ū·h(t).
    pub prescribed: Vec<(f64, TimeFunction)>,
}

/// The time-integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Integrator {
    /// Newmark β = 1/4, γ = 1/2 (trapezoidal rule): no numerical damping.
    #[default]
    AverageAcceleration,
    /// Hilber–Hughes–Taylor with dissipation α ∈ [0, 1/3] (γ = 1/2 + α, β = (1 + α)²/4).
    Hht {
        /// The HHT parameter α (dimensionless; 0 gives average acceleration).
        alpha: f64,
    },
}

impl Integrator {
    /// (α, β, γ).
    fn parameters(self) -> Result<(f64, f64, f64), CoreError> {
        let alpha = match self {
            Integrator::AverageAcceleration => 0.0,
            Integrator::Hht { alpha } => alpha,
        };
        if !(0.0..=1.0 / 3.0).contains(&alpha) {
            return Err(CoreError::InvalidAnalysis {
                message: format!("HHT α = {alpha} is out of range; use 0 ≤ α ≤ 1/3 (e.g. 0.05)"),
            });
        }
        Ok((alpha, 0.25 * (1.0 + alpha) * (1.0 + alpha), 0.5 + alpha))
    }
}

/// Newmark / HHT time integration of an assembled system with eliminated constraints.
///
/// Built once per step size: reduction maps, reduced K, C, M and the factored effective
/// stiffness. [`TransientSolver::run`] then allocates nothing per step.
#[derive(Debug, Clone)]
pub struct TransientSolver {
    elimination: Elimination,
    dofs: Vec<Dof>,
    n_full: usize,
    free: Vec<usize>,
    constrained: Vec<usize>,
    k: Vec<f64>,
    m: Vec<f64>,
    c: Vec<f64>,
    kr: Vec<f64>,
    mr: Vec<f64>,
    cr: Vec<f64>,
    effective: Vec<f64>,
    cholesky: CholeskySolver,
    alpha: f64,
    beta: f64,
    gamma: f64,
    dt: f64,
}

fn check_step(dt: f64) -> Result<(), CoreError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(CoreError::InvalidAnalysis { message: format!("time step dt = {dt} s must be finite and > 0") })
    }
}

impl TransientSolver {
    /// Prepares the integration of K, M, C (value arrays on `pattern`) with the DOFs `constrained`
    /// eliminated, time step `dt` (s).
    #[allow(clippy::too_many_arguments)]
    pub fn try_new(
        map: &DofMap,
        pattern: &SparsePattern,
        constrained: &[Dof],
        k: &[f64],
        m: &[f64],
        c: &[f64],
        integrator: Integrator,
        dt: f64,
    ) -> Result<Self, CoreError> {
        let (alpha, beta, gamma) = integrator.parameters()?;
        check_step(dt)?;
        pattern.check_values(&[("stiffness", k), ("mass", m), ("damping", c)])?;
        for (what, values) in [("mass", m), ("damping", c)] {
            let bad: Vec<Dof> = (0..pattern.n())
                .filter(|&i| values[pattern.position(i, i).expect("diagonal stored")] < 0.0)
                .map(|i| map.dofs()[i])
                .collect();
            if !bad.is_empty() {
                return Err(CoreError::InvalidAnalysis {
                    message: format!(
                        "the {what} matrix has a negative diagonal at {}; masses and damping coefficients must be >= 0",
                        bad.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
                    ),
                });
            }
        }
        let elimination = Elimination::try_new(map, pattern, constrained)?;
        let reduced = elimination.pattern().clone();
        let nnz = reduced.nnz();
        let (mut kr, mut mr, mut cr) = (vec![0.0; nnz], vec![0.0; nnz], vec![0.0; nnz]);
        elimination.reduce_matrix_into(k, &mut kr);
        elimination.reduce_matrix_into(m, &mut mr);
        elimination.reduce_matrix_into(c, &mut cr);
        let constrained_idx = constrained.iter().map(|&d| map.try_index(d)).collect::<Result<Vec<_>, _>>()?;
        let mut solver = Self {
            free: elimination.system_dofs().to_vec(),
            cholesky: CholeskySolver::try_new(&reduced)?,
            elimination,
            dofs: map.dofs().to_vec(),
            n_full: map.len(),
            constrained: constrained_idx,
            k: k.to_vec(),
            m: m.to_vec(),
            c: c.to_vec(),
            kr,
            mr,
            cr,
            effective: vec![0.0; nnz],
            alpha,
            beta,
            gamma,
            dt: f64::NAN,
        };
        solver.set_time_step(dt)?;
        Ok(solver)
    }

    /// The current time step, in s.
    pub fn time_step(&self) -> f64 {
        self.dt
    }

    /// Changes the time step (s) and refactors the effective stiffness (numeric phase only).
    pub fn set_time_step(&mut self, dt: f64) -> Result<(), CoreError> {
        check_step(dt)?;
        let (a0, a1) = (1.0 / (self.beta * dt * dt), self.gamma / (self.beta * dt));
        let w = 1.0 - self.alpha;
        for (((e, &k), &m), &c) in self.effective.iter_mut().zip(&self.kr).zip(&self.mr).zip(&self.cr) {
            *e = a0 * m + w * (a1 * c + k);
        }
        if let Err(FactorError::NotPositiveDefinite { .. }) = self.cholesky.factor(&self.effective) {
            let rows = mechanism_rows(self.elimination.pattern(), &self.effective);
            return Err(CoreError::SingularSystem {
                dofs: rows.into_iter().map(|r| self.dofs[self.free[r]]).collect(),
            });
        }
        self.dt = dt;
        Ok(())
    }

    /// Number of steps a run to `t_end` (s) takes: ⌈t_end / Δt⌉, ignoring a remainder below
    /// 1e-9 Δt (rounding of the division).
    pub fn steps_to(&self, t_end: f64) -> Result<usize, CoreError> {
        if !(t_end.is_finite() && t_end >= self.dt) {
            return Err(CoreError::InvalidAnalysis {
                message: format!(
                    "end time t_end = {t_end} s must be finite and at least one time step (dt = {} s)",
                    self.dt
                ),
            });
        }
        Ok((t_end / self.dt - 1e-9).ceil() as usize)
    }

    /// Integrates from t = 0 to `t_end` (s) from full initial displacements `u0` (m, rad) and
    /// velocities `v0`; prescribed DOFs take their values from `excitation` instead. Calls
    /// `observe(t, u, v, a)` with full vectors at t = 0 and after every step. Returns the number
    /// of steps taken.
    pub fn run<F: FnMut(f64, &[f64], &[f64], &[f64])>(
        &mut self,
        excitation: &Excitation,
        u0: &[f64],
        v0: &[f64],
        t_end: f64,
        mut observe: F,
    ) -> Result<usize, CoreError> {
        let n_steps = self.steps_to(t_end)?;
        let n = self.n_full;
        for (what, v) in [("initial displacements", u0), ("initial velocities", v0)] {
            if v.len() != n {
                return Err(CoreError::LengthMismatch { what, got: v.len(), expected: n });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(CoreError::NonFinite { what: what.to_string() });
            }
        }
        if excitation.prescribed.len() != self.constrained.len() {
            return Err(CoreError::LengthMismatch {
                what: "prescribed motions",
                got: excitation.prescribed.len(),
                expected: self.constrained.len(),
            });
        }
        for (i, _, h) in &excitation.forces {
            if *i >= n {
                return Err(CoreError::LengthMismatch { what: "force equation index", got: *i, expected: n });
            }
            h.validate().map_err(|message| CoreError::InvalidAnalysis { message })?;
        }
        for (v, h) in &excitation.prescribed {
            if !v.is_finite() {
                return Err(CoreError::NonFinite { what: "a prescribed amplitude".into() });
            }
            h.validate().map_err(|message| CoreError::InvalidAnalysis { message })?;
        }
        let a_init_dofs: Vec<Dof> = self.free.iter().map(|&i| self.dofs[i]).collect();
        let Self { elimination, free, constrained, k, m, c, kr, mr, cr, cholesky, alpha, beta, gamma, dt, .. } = self;
        let (alpha, beta, gamma, dt) = (*alpha, *beta, *gamma, *dt);
        let (free, constrained, elimination, cholesky) = (&*free, &*constrained, &*elimination, cholesky);
        let nf = free.len();
        let np = constrained.len();
        let reduced = elimination.pattern();
        let a0 = 1.0 / (beta * dt * dt);
        let a1 = gamma / (beta * dt);
        let a2 = 1.0 / (beta * dt);
        let a3 = 0.5 / beta - 1.0;
        let a4 = gamma / beta - 1.0;
        let a5 = dt * (0.5 * gamma / beta - 1.0);
        let w = 1.0 - alpha;

        // Buffers (allocated once per run).
        let mut f = vec![0.0; n];
        let zeros = vec![0.0; n];
        let (mut up, mut vp, mut ap) = (vec![0.0; np], vec![0.0; np], vec![0.0; np]);
        let (mut g_ck, mut g_ck_old, mut g_m) = (vec![0.0; nf], vec![0.0; nf], vec![0.0; nf]);
        let mut tmp = vec![0.0; nf];
        let mut x = vec![0.0; nf];
        let mut y = vec![0.0; nf];
        let mut rhs = vec![0.0; nf];
        let (mut uf, mut vf) = (vec![0.0; nf], vec![0.0; nf]);
        let (mut ufull, mut vfull, mut afull) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);

        // Free-row forcing at time t: g_ck = f_f − K_fp u_p − C_fp v_p, g_m = −M_fp a_p.
        let forcing = |t: f64,
                       f: &mut [f64],
                       up: &mut [f64],
                       vp: &mut [f64],
                       ap: &mut [f64],
                       g_ck: &mut [f64],
                       g_m: &mut [f64],
                       tmp: &mut [f64]| {
            f.fill(0.0);
            for &(i, amp, h) in &excitation.forces {
                f[i] += amp * h.eval(t).0;
            }
            for (c, &(amp, h)) in excitation.prescribed.iter().enumerate() {
                let (h0, h1, h2) = h.eval(t);
                (up[c], vp[c], ap[c]) = (amp * h0, amp * h1, amp * h2);
            }
            elimination.reduce_rhs_into(k, f, up, g_ck);
            elimination.reduce_rhs_into(c, &zeros, vp, tmp);
            for (g, t) in g_ck.iter_mut().zip(tmp.iter()) {
                *g += t;
            }
            elimination.reduce_rhs_into(m, &zeros, ap, g_m);
        };

        // Initial state.
        for (r, &i) in free.iter().enumerate() {
            uf[r] = u0[i];
            vf[r] = v0[i];
        }
        forcing(0.0, &mut f, &mut up, &mut vp, &mut ap, &mut g_ck, &mut g_m, &mut tmp);
        // residual = g_ck + g_m − C v − K u
        reduced.mul_vec_into(cr, &vf, &mut x);
        reduced.mul_vec_into(kr, &uf, &mut y);
        for r in 0..nf {
            rhs[r] = g_ck[r] + g_m[r] - x[r] - y[r];
        }
        let mut af = initial_acceleration(reduced, mr, &rhs, |i| a_init_dofs[i])?;
        let mut expand = |t: f64, uf: &[f64], vf: &[f64], af: &[f64], up: &[f64], vp: &[f64], ap: &[f64]| {
            for (r, &i) in free.iter().enumerate() {
                (ufull[i], vfull[i], afull[i]) = (uf[r], vf[r], af[r]);
            }
            for (c, &i) in constrained.iter().enumerate() {
                (ufull[i], vfull[i], afull[i]) = (up[c], vp[c], ap[c]);
            }
            observe(t, &ufull, &vfull, &afull);
        };
        expand(0.0, &uf, &vf, &af, &up, &vp, &ap);
        std::mem::swap(&mut g_ck, &mut g_ck_old);

        for step in 1..=n_steps {
            let t1 = step as f64 * dt;
            forcing(t1, &mut f, &mut up, &mut vp, &mut ap, &mut g_ck, &mut g_m, &mut tmp);
            // x = a0 u + a2 v + a3 a (for M);  y = w (a1 u + a4 v + a5 a) − α v (for C).
            for r in 0..nf {
                x[r] = a0 * uf[r] + a2 * vf[r] + a3 * af[r];
                y[r] = w * (a1 * uf[r] + a4 * vf[r] + a5 * af[r]) - alpha * vf[r];
            }
            reduced.mul_vec_into(mr, &x, &mut rhs);
            reduced.mul_vec_into(cr, &y, &mut tmp);
            for r in 0..nf {
                rhs[r] += tmp[r] + w * g_ck[r] + alpha * g_ck_old[r] + g_m[r];
            }
            if alpha != 0.0 {
                reduced.mul_vec_into(kr, &uf, &mut tmp);
                for r in 0..nf {
                    rhs[r] -= alpha * tmp[r];
                }
            }
            cholesky.solve_in_place(&mut rhs);
            for r in 0..nf {
                let u1 = rhs[r];
                let acc = a0 * (u1 - uf[r]) - a2 * vf[r] - a3 * af[r];
                vf[r] += dt * ((1.0 - gamma) * af[r] + gamma * acc);
                af[r] = acc;
                uf[r] = u1;
            }
            if uf.iter().any(|v| !v.is_finite()) {
                return Err(CoreError::NonFinite { what: format!("the displacements at step {step} (t = {t1} s)") });
            }
            expand(t1, &uf, &vf, &af, &up, &vp, &ap);
            std::mem::swap(&mut g_ck, &mut g_ck_old);
        }
        Ok(n_steps)
    }
}

/// The initial acceleration from M a = f − C v − K u on the DOFs that carry mass (reduced
/// numbering); massless DOFs get 0.
fn initial_acceleration(
    reduced: &SparsePattern,
    mr: &[f64],
    residual: &[f64],
    dof: impl Fn(usize) -> Dof,
) -> Result<Vec<f64>, CoreError> {
    let n = reduced.n();
    let diag: Vec<f64> = (0..n).map(|i| mr[reduced.position(i, i).expect("diagonal")]).collect();
    let massive: Vec<usize> = (0..n).filter(|&i| diag[i] > 0.0).collect();
    let mut a = vec![0.0; n];
    if massive.is_empty() {
        return Ok(a);
    }
    let dense = reduced.to_dense(mr);
    let mm = Mat::from_fn(massive.len(), massive.len(), |i, j| dense[massive[i]][massive[j]]);
    let llt = mm
        .llt(Side::Lower)
        .map_err(|_| CoreError::IndefiniteMass { dofs: massive.iter().map(|&i| dof(i)).collect() })?;
    let rhs = Mat::from_fn(massive.len(), 1, |i, _| residual[massive[i]]);
    let x = faer::linalg::solvers::Solve::solve(&llt, &rhs);
    for (r, &i) in massive.iter().enumerate() {
        a[i] = x[(r, 0)];
    }
    Ok(a)
}
