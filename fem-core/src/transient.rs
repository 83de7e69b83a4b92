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
use crate::diagnosis::Failed;
use crate::dof::Dof;
use crate::error::Compact;
use crate::error::CoreError;
use crate::linalg::CholeskySolver;
use crate::numbering::DofMap;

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
            TimeFunction::RampHold { ramp } => {
                Err(format!("RampHold ramp = {} s must be finite and > 0", Compact(ramp)))
            }
            TimeFunction::Sine { frequency, phase } if !(frequency.is_finite() && phase.is_finite()) => Err(format!(
                "Sine frequency = {} Hz and phase = {} rad must be finite",
                Compact(frequency),
                Compact(phase)
            )),
            // The acceleration h″ = −(2π f)² h must be finite too (f up to about 2e153 Hz).
            TimeFunction::Sine { frequency, .. } if !(2.0 * std::f64::consts::PI * frequency).powi(2).is_finite() => {
                Err(format!(
                    "Sine frequency = {} Hz is too large: its acceleration factor (2π f)² overflows f64 (f must be \
                     below about 2e153 Hz, and well below 1 / dt to be resolved)",
                    Compact(frequency)
                ))
            }
            TimeFunction::Sine { .. } => Ok(()),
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
    pub(crate) fn parameters(self) -> Result<(f64, f64, f64), CoreError> {
        let alpha = match self {
            Integrator::AverageAcceleration => 0.0,
            Integrator::Hht { alpha } => alpha,
        };
        if !(0.0..=1.0 / 3.0).contains(&alpha) {
            return Err(CoreError::InvalidAnalysis {
                message: format!(
                    "HHT α = {alpha} is out of range; use 0 ≤ α ≤ 1/3 (e.g. 0.05)",
                    alpha = crate::error::Compact(alpha)
                ),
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

/// Checks that the mass and damping matrices `m`, `c` (on `pattern`) have no negative diagonal.
pub(crate) fn check_diagonals(map: &DofMap, pattern: &SparsePattern, m: &[f64], c: &[f64]) -> Result<(), CoreError> {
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
    Ok(())
}

pub(crate) fn check_step(dt: f64) -> Result<(), CoreError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(CoreError::InvalidAnalysis {
            message: format!("time step dt = {dt} s must be finite and > 0", dt = crate::error::Compact(dt)),
        })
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
        check_diagonals(map, pattern, m, c)?;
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
        self.check_effective(dt, a0, a1)?;
        if let Err(failure) = self.cholesky.factor(&self.effective) {
            // Stiffness ratios are judged on the reduced K (constraints are eliminated exactly).
            let reduced = self.elimination.pattern();
            let rows: Vec<usize> = (0..reduced.n()).collect();
            let dofs: Vec<Dof> = self.free.iter().map(|&i| self.dofs[i]).collect();
            let failed = Failed {
                system: (reduced, &self.effective),
                stiffness: (reduced, &self.kr),
                system_rows: &rows,
                dofs: &dofs,
            };
            return Err(failed.error(failure));
        }
        self.dt = dt;
        Ok(())
    }

    /// An overflow of the effective stiffness (coefficients `a0` = 1/(β Δt²), `a1` = γ/(β Δt)),
    /// by its term: a huge mass or damping is named as such, not as a stiffness problem.
    fn check_effective(&self, dt: f64, a0: f64, a1: f64) -> Result<(), CoreError> {
        let reduced = self.elimination.pattern();
        let Some((row, p)) =
            (0..reduced.n()).flat_map(|j| reduced.column(j)).find(|&(_, p)| !self.effective[p].is_finite())
        else {
            return Ok(());
        };
        let w = 1.0 - self.alpha;
        let (mass, damping) = ((a0 * self.mr[p]).abs(), (w * a1 * self.cr[p]).abs());
        let (term, fix) = if !mass.is_finite() || mass >= damping.max((w * self.kr[p]).abs()) {
            ("mass term M/(β·dt²)", "check the masses and densities there (and the unit of mass), or use a larger dt")
        } else if !damping.is_finite() || damping >= (w * self.kr[p]).abs() {
            (
                "damping term γ·C/(β·dt)",
                "check the damping there: the Rayleigh coefficients rayleigh_mass (1/s) and rayleigh_stiffness (s), and the dashpots",
            )
        } else {
            ("stiffness K", "check the element parameters there")
        };
        Err(CoreError::EffectiveOverflow { dof: self.dofs[self.free[row]], term, fix, dt })
    }

    /// Number of steps a run to `t_end` (s) takes: ⌈t_end / Δt⌉, ignoring a remainder below
    /// 1e-9 Δt (rounding of the division).
    pub fn steps_to(&self, t_end: f64) -> Result<usize, CoreError> {
        steps_to(t_end, self.dt)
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
        self.check_run(excitation, u0, v0)?;
        let mut run = Run::new(self, excitation);
        run.start(u0, v0)?;
        run.observe(0.0, &mut observe);
        for step in 1..=n_steps {
            let t1 = step as f64 * run.solver.dt;
            run.step(t1);
            if run.uf.iter().any(|v| !v.is_finite()) {
                return Err(CoreError::NonFinite { what: format!("the displacements at step {step} (t = {t1} s)") });
            }
            run.observe(t1, &mut observe);
        }
        Ok(n_steps)
    }

    /// Checks the lengths and values of a run's initial state and excitation.
    fn check_run(&self, excitation: &Excitation, u0: &[f64], v0: &[f64]) -> Result<(), CoreError> {
        check_run(self.n_full, self.constrained.len(), excitation, u0, v0)
    }
}

/// Number of steps of size `dt` (s) to `t_end` (s): ⌈t_end / Δt⌉, ignoring a remainder below
/// 1e-9 Δt; an error unless t_end is finite and at least one step.
pub(crate) fn steps_to(t_end: f64, dt: f64) -> Result<usize, CoreError> {
    if !(t_end.is_finite() && t_end >= dt) {
        return Err(CoreError::InvalidAnalysis {
            message: format!(
                "end time t_end = {t_end} s must be finite and at least one time step (dt = {dt} s)",
                t_end = crate::error::Compact(t_end),
                dt = crate::error::Compact(dt)
            ),
        });
    }
    Ok((t_end / dt - 1e-9).ceil() as usize)
}

/// Checks a run's initial state and excitation for `n` equations and `n_constrained`
/// prescribed DOFs: lengths, finite values, valid time functions.
pub(crate) fn check_run(
    n: usize,
    n_constrained: usize,
    excitation: &Excitation,
    u0: &[f64],
    v0: &[f64],
) -> Result<(), CoreError> {
    for (what, v) in [("initial displacements", u0), ("initial velocities", v0)] {
        if v.len() != n {
            return Err(CoreError::LengthMismatch { what, got: v.len(), expected: n });
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(CoreError::NonFinite { what: what.to_string() });
        }
    }
    if excitation.prescribed.len() != n_constrained {
        return Err(CoreError::LengthMismatch {
            what: "prescribed motions",
            got: excitation.prescribed.len(),
            expected: n_constrained,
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
    Ok(())
}

/// The state and buffers of one [`TransientSolver::run`] (allocated once per run): free
/// displacements, velocities and accelerations (`uf`, `vf`, `af`), prescribed ones (`up`, `vp`,
/// `ap`), the free-row forcing g_ck = f_f − K_fp u_p − C_fp v_p (now and at the previous step)
/// and g_m = −M_fp a_p, and scratch.
struct Run<'s> {
    solver: &'s mut TransientSolver,
    excitation: &'s Excitation,
    f: Vec<f64>,
    zeros: Vec<f64>,
    up: Vec<f64>,
    vp: Vec<f64>,
    ap: Vec<f64>,
    g_ck: Vec<f64>,
    g_ck_old: Vec<f64>,
    g_m: Vec<f64>,
    tmp: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    rhs: Vec<f64>,
    uf: Vec<f64>,
    vf: Vec<f64>,
    af: Vec<f64>,
    full: [Vec<f64>; 3],
}

impl<'s> Run<'s> {
    fn new(solver: &'s mut TransientSolver, excitation: &'s Excitation) -> Self {
        let (n, nf, np) = (solver.n_full, solver.free.len(), solver.constrained.len());
        let zeros = |len: usize| vec![0.0; len];
        Self {
            solver,
            excitation,
            f: zeros(n),
            zeros: zeros(n),
            up: zeros(np),
            vp: zeros(np),
            ap: zeros(np),
            g_ck: zeros(nf),
            g_ck_old: zeros(nf),
            g_m: zeros(nf),
            tmp: zeros(nf),
            x: zeros(nf),
            y: zeros(nf),
            rhs: zeros(nf),
            uf: zeros(nf),
            vf: zeros(nf),
            af: zeros(nf),
            full: [zeros(n), zeros(n), zeros(n)],
        }
    }

    /// The prescribed motion and the free-row forcing g_ck, g_m at time `t` (s).
    fn forcing(&mut self, t: f64) {
        let s = &*self.solver;
        self.f.fill(0.0);
        for &(i, amp, h) in &self.excitation.forces {
            self.f[i] += amp * h.eval(t).0;
        }
        for (c, &(amp, h)) in self.excitation.prescribed.iter().enumerate() {
            let (h0, h1, h2) = h.eval(t);
            (self.up[c], self.vp[c], self.ap[c]) = (amp * h0, amp * h1, amp * h2);
        }
        s.elimination.reduce_rhs_into(&s.k, &self.f, &self.up, &mut self.g_ck);
        s.elimination.reduce_rhs_into(&s.c, &self.zeros, &self.vp, &mut self.tmp);
        for (g, t) in self.g_ck.iter_mut().zip(&self.tmp) {
            *g += t;
        }
        s.elimination.reduce_rhs_into(&s.m, &self.zeros, &self.ap, &mut self.g_m);
    }

    /// The initial state: the free part of `u0`, `v0` and the acceleration from
    /// M a₀ = g_ck + g_m − C v₀ − K u₀ on the DOFs with mass.
    fn start(&mut self, u0: &[f64], v0: &[f64]) -> Result<(), CoreError> {
        for (r, &i) in self.solver.free.iter().enumerate() {
            (self.uf[r], self.vf[r]) = (u0[i], v0[i]);
        }
        self.forcing(0.0);
        let s = &*self.solver;
        let reduced = s.elimination.pattern();
        reduced.mul_vec_into(&s.cr, &self.vf, &mut self.x);
        reduced.mul_vec_into(&s.kr, &self.uf, &mut self.y);
        for r in 0..self.rhs.len() {
            self.rhs[r] = self.g_ck[r] + self.g_m[r] - self.x[r] - self.y[r];
        }
        self.af = initial_acceleration(reduced, &s.mr, &self.rhs, |i| s.dofs[s.free[i]])?;
        std::mem::swap(&mut self.g_ck, &mut self.g_ck_old);
        Ok(())
    }

    /// One step to time `t1` (s).
    fn step(&mut self, t1: f64) {
        self.forcing(t1);
        let s = &mut *self.solver;
        let (alpha, beta, gamma, dt) = (s.alpha, s.beta, s.gamma, s.dt);
        let (a0, a1, a2) = (1.0 / (beta * dt * dt), gamma / (beta * dt), 1.0 / (beta * dt));
        let (a3, a4, a5) = (0.5 / beta - 1.0, gamma / beta - 1.0, dt * (0.5 * gamma / beta - 1.0));
        let w = 1.0 - alpha;
        let reduced = s.elimination.pattern();
        // x = a0 u + a2 v + a3 a (for M);  y = w (a1 u + a4 v + a5 a) − α v (for C).
        for r in 0..self.uf.len() {
            let (u, v, a) = (self.uf[r], self.vf[r], self.af[r]);
            self.x[r] = a0 * u + a2 * v + a3 * a;
            self.y[r] = w * (a1 * u + a4 * v + a5 * a) - alpha * v;
        }
        reduced.mul_vec_into(&s.mr, &self.x, &mut self.rhs);
        reduced.mul_vec_into(&s.cr, &self.y, &mut self.tmp);
        for r in 0..self.rhs.len() {
            self.rhs[r] += self.tmp[r] + w * self.g_ck[r] + alpha * self.g_ck_old[r] + self.g_m[r];
        }
        if alpha != 0.0 {
            reduced.mul_vec_into(&s.kr, &self.uf, &mut self.tmp);
            self.rhs.iter_mut().zip(&self.tmp).for_each(|(r, t)| *r -= alpha * t);
        }
        s.cholesky.solve_in_place(&mut self.rhs);
        for r in 0..self.uf.len() {
            let u1 = self.rhs[r];
            let acc = a0 * (u1 - self.uf[r]) - a2 * self.vf[r] - a3 * self.af[r];
            self.vf[r] += dt * ((1.0 - gamma) * self.af[r] + gamma * acc);
            self.af[r] = acc;
            self.uf[r] = u1;
        }
        std::mem::swap(&mut self.g_ck, &mut self.g_ck_old);
    }

    /// Calls `observe(t, u, v, a)` with the full vectors.
    fn observe<F: FnMut(f64, &[f64], &[f64], &[f64])>(&mut self, t: f64, observe: &mut F) {
        let [u, v, a] = &mut self.full;
        for (r, &i) in self.solver.free.iter().enumerate() {
            (u[i], v[i], a[i]) = (self.uf[r], self.vf[r], self.af[r]);
        }
        for (c, &i) in self.solver.constrained.iter().enumerate() {
            (u[i], v[i], a[i]) = (self.up[c], self.vp[c], self.ap[c]);
        }
        observe(t, u, v, a);
    }
}

/// The initial acceleration from M a = f − C v − K u on the DOFs that carry mass (reduced
/// numbering); massless DOFs get 0.
pub(crate) fn initial_acceleration(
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
