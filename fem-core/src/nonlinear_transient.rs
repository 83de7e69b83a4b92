//! Nonlinear transient analysis: Newmark (average acceleration) or HHT-α time integration with
//! Newton–Raphson iterations in every step, on the elements' internal forces f_int(u) and
//! tangents K_t(u) ([`Element::internal_force_into`], [`Element::tangent_into`]).
//!
//! The equation of motion is M ü + C u̇ + f_int(u) = f(t), M and C constant (assembled once,
//! the reference configuration's, as the corotational elements give them), u the total
//! displacements (rotations as total angles). Each step from t₀ to t₁ = t₀ + Δt solves, for
//! u₁ on the free DOFs, the HHT-α residual in its **force-weighted** form (the nonlinear
//! extension of [`crate::TransientSolver`]'s, which it equals for f_int = K u):
//!
//! ```text
//! r(u₁) = (1 − α) f₁ + α f₀ − M a₁ − (1 − α)(C v₁ + f_int(u₁)) − α (C v₀ + f_int(u₀)) = 0,
//! a₁ = a₀(u₁ − u₀) − a₂ v₀ − a₃ a₀ ,   v₁ = v₀ + Δt [(1 − γ) a₀ + γ a₁],
//! a₀ = 1/(β Δt²), a₁ = γ/(β Δt), a₂ = 1/(β Δt), a₃ = 1/(2β) − 1,  γ = 1/2 + α, β = (1 + α)²/4,
//! ```
//!
//! (the a's without index being the step's constants, the indexed ones accelerations) by
//! Newton: K̂ δu = r with the effective tangent K̂ = a₀ M + (1 − α)(a₁ C + K_t(u₁)), u₁ ← u₁ + δu,
//! from the predictor u₁ = u₀. α = 0 is the average-acceleration rule (no numerical
//! dissipation; for a conservative nonlinear system the energy is conserved to the rule's
//! O(Δt²) error rather than exactly).
//!
//! Constraints are eliminated exactly: prescribed DOFs move as u_p(t) = ū·h(t) with the
//! analytic velocity ū·h′ and acceleration ū·h″ of the [`TimeFunction`] h
//! ([`Excitation::prescribed`]); they enter every term of r through the full vectors. The
//! initial acceleration solves M a = f(0) − C v₀ − f_int(u₀) on the free DOFs that carry mass
//! (massless ones start at 0), as in [`crate::TransientSolver`].
//!
//! # Convergence test
//!
//! After each Newton update, with norms over all DOFs except where said (Euclidean, over DOFs
//! of mixed units as in [`crate::NonlinearSolver`]), both must hold:
//!
//! - residual: ‖r‖ (free DOFs) ≤ `residual_tolerance` · max(‖M a₁‖, ‖C v₁‖, ‖f_int(u₁)‖, ‖f₁‖)
//!   plus [`ROUNDING_FLOOR`] · ε · max|K̂| · ‖u₁‖ (the rounding level of forces computed from
//!   a state stored in f64, see [`crate::NonlinearSolver`]);
//! - increment: ‖δu‖ ≤ `increment_tolerance` · ‖u₁‖.
//!
//! A step that does not converge in `max_iterations`, or whose state becomes non-finite, or
//! whose K̂ cannot be factored, is retried from the last converged state with Δt halved, down
//! to Δt / 2^`max_cuts`; the halved size is kept up to the end of that nominal step, then Δt
//! is restored. When the smallest step fails too the run stops with
//! [`CoreError::TransientNoConvergence`], naming the time of the last converged step.
//!
//! ```
//! use fem_core::{Assembler, Dof, DofKind, DofMap, Element, Excitation, Integrator, MassLumping, MatrixKind,
//!     NodeId, NonlinearTransientSettings, NonlinearTransientSolver, TimeFunction};
//! /// A mass of 1 kg on a hardening spring, f = k u + c u³ (k = 100 N/m, c = 1e4 N/m³).
//! struct Duffing { dofs: [Dof; 1] }
//! impl Element for Duffing {
//!     fn dofs(&self) -> &[Dof] { &self.dofs }
//!     fn stiffness_into(&self, k: &mut [f64]) { k[0] = 100.0 }
//!     fn mass_into(&self, m: &mut [f64], _: MassLumping) { m[0] = 1.0 }
//!     fn internal_force_into(&self, u: &[f64], f: &mut [f64]) { f[0] = 100.0 * u[0] + 1e4 * u[0].powi(3) }
//!     fn tangent_into(&self, u: &[f64], k: &mut [f64]) { k[0] = 100.0 + 3e4 * u[0] * u[0] }
//!     fn is_nonlinear(&self) -> bool { true }
//! }
//! let e = [Duffing { dofs: [Dof::new(NodeId(0), DofKind::Ux)] }];
//! let map = DofMap::from_elements(&e);
//! let asm = Assembler::try_new(&map, &e).unwrap();
//! let m = asm.assemble(&e, MatrixKind::Mass(MassLumping::Consistent)).unwrap();
//! let c = asm.assemble(&e, MatrixKind::Damping).unwrap();
//! let settings = NonlinearTransientSettings::new(Integrator::AverageAcceleration, 1e-3);
//! let mut solver = NonlinearTransientSolver::try_new(&map, &asm, &e, &[], &m, &c, settings).unwrap();
//! // Released from u = 0.1 m at rest: the energy ½k u² + ¼c u⁴ = 0.75 J is kept.
//! let mut worst = 0.0f64;
//! solver.run(&asm, &e, &Excitation::default(), &[0.1], &[0.0], 1.0, |_, u, v, _| {
//!     let energy = 0.5 * v[0] * v[0] + 50.0 * u[0] * u[0] + 2500.0 * u[0].powi(4);
//!     worst = worst.max((energy - 0.75).abs() / 0.75);
//! }).unwrap();
//! assert!(worst < 1e-3, "{worst}");
//! ```

use crate::assembly::{Assembler, SparsePattern};
use crate::constraints::{ConstraintStrategy, Elimination};
use crate::dof::Dof;
use crate::element::Element;
use crate::error::CoreError;
use crate::linalg::{CholeskySolver, FactorError};
use crate::nonlinear::{Evaluation, ROUNDING_FLOOR, check_len, element_rows, evaluate_into};
use crate::numbering::DofMap;
use crate::transient::{
    Excitation, Integrator, check_diagonals, check_run, check_step, initial_acceleration, steps_to,
};

/// Settings of a nonlinear transient analysis (see the module documentation for the test).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonlinearTransientSettings {
    /// Average acceleration or HHT-α.
    pub integrator: Integrator,
    /// The nominal time step Δt, in s (> 0).
    pub dt: f64,
    /// Newton iterations allowed per step before it is cut (≥ 1).
    pub max_iterations: usize,
    /// Relative residual tolerance (in (0, 1), dimensionless).
    pub residual_tolerance: f64,
    /// Relative displacement-increment tolerance (in (0, 1), dimensionless).
    pub increment_tolerance: f64,
    /// How many times a step may be halved (the smallest is Δt / 2^max_cuts).
    pub max_cuts: usize,
}

impl NonlinearTransientSettings {
    /// `integrator` with time step `dt` (s), 25 iterations, tolerances 1e-8 (as the static
    /// [`crate::NonlinearSettings`]) and 10 cuts (steps down to Δt/1024).
    pub fn new(integrator: Integrator, dt: f64) -> Self {
        Self { integrator, dt, max_iterations: 25, residual_tolerance: 1e-8, increment_tolerance: 1e-8, max_cuts: 10 }
    }

    /// Checks the settings; the error says which one and what is allowed.
    pub fn validate(&self) -> Result<(), CoreError> {
        let bad = |message: String| Err(CoreError::InvalidAnalysis { message });
        self.integrator.parameters()?;
        check_step(self.dt)?;
        if self.max_iterations == 0 || self.max_iterations > 10_000 {
            return bad(format!("max_iterations = {} is invalid; give 1 to 10000", self.max_iterations));
        }
        if self.max_cuts > 40 {
            return bad(format!("max_cuts = {} is invalid; give at most 40 (a step of dt/2^40)", self.max_cuts));
        }
        for (name, v) in
            [("residual_tolerance", self.residual_tolerance), ("increment_tolerance", self.increment_tolerance)]
        {
            if !(v > 0.0 && v < 1.0) {
                return bad(format!(
                    "{name} = {v} is invalid; it must be in (0, 1), e.g. 1e-8",
                    v = crate::error::Compact(v)
                ));
            }
        }
        Ok(())
    }
}

/// One converged time step, as passed to the observer of [`NonlinearTransientSolver::run`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TransientStep {
    /// Time reached, in s.
    pub time: f64,
    /// The step size taken, in s (Δt, or Δt/2^k in a cut step; 0 for the initial state).
    pub dt: f64,
    /// Newton iterations the step took (0 for the initial state).
    pub iterations: usize,
    /// Its final relative residual ‖r‖ / max(‖M a‖, ‖C v‖, ‖f_int‖, ‖f‖) (dimensionless).
    pub residual: f64,
}

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TransientRunSummary {
    /// Converged steps, the sub-steps of cut steps counted one by one.
    pub steps: usize,
    /// Nominal steps that had to be cut.
    pub cut_steps: usize,
    /// Newton iterations in all converged steps.
    pub iterations: usize,
    /// The largest relative residual of a converged step.
    pub max_residual: f64,
}

/// Newmark / HHT-α time integration with Newton iterations of a fixed set of elements under
/// Dirichlet constraints (eliminated exactly); see the module documentation.
#[derive(Debug, Clone)]
pub struct NonlinearTransientSolver {
    settings: NonlinearTransientSettings,
    alpha: f64,
    beta: f64,
    gamma: f64,
    dofs: Vec<Dof>,
    elimination: Elimination,
    cholesky: CholeskySolver,
    /// Equation indices of the free DOFs (reduced order) and of the constrained ones (as given).
    free: Vec<usize>,
    constrained: Vec<usize>,
    /// Mass and damping on the assembler's pattern, and the reduced mass.
    m: Vec<f64>,
    c: Vec<f64>,
    mr: Vec<f64>,
    element_rows: Vec<usize>,
    offsets: Vec<usize>,
}

impl NonlinearTransientSolver {
    /// Prepares the integration of `elements` (numbered by `map`, assembled by `assembler`) with
    /// mass `m` and damping `c` (value arrays on the assembler's pattern, kg and N·s/m) and
    /// the DOFs `constrained` prescribed.
    pub fn try_new<E: Element>(
        map: &DofMap,
        assembler: &Assembler,
        elements: &[E],
        constrained: &[Dof],
        m: &[f64],
        c: &[f64],
        settings: NonlinearTransientSettings,
    ) -> Result<Self, CoreError> {
        settings.validate()?;
        let (alpha, beta, gamma) = settings.integrator.parameters()?;
        let pattern: &SparsePattern = assembler.pattern();
        pattern.check_values(&[("mass", m), ("damping", c)])?;
        check_diagonals(map, pattern, m, c)?;
        let elimination = Elimination::try_new(map, pattern, constrained)?;
        let mut mr = vec![0.0; elimination.pattern().nnz()];
        elimination.reduce_matrix_into(m, &mut mr);
        let (element_rows, offsets) = element_rows(map, elements)?;
        Ok(Self {
            settings,
            alpha,
            beta,
            gamma,
            dofs: map.dofs().to_vec(),
            cholesky: CholeskySolver::try_new(elimination.pattern())?,
            free: elimination.system_dofs().to_vec(),
            constrained: constrained.iter().map(|&d| map.try_index(d)).collect::<Result<Vec<_>, _>>()?,
            elimination,
            m: m.to_vec(),
            c: c.to_vec(),
            mr,
            element_rows,
            offsets,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &NonlinearTransientSettings {
        &self.settings
    }

    /// Integrates from t = 0 to `t_end` (s; ⌈t_end/Δt⌉ nominal steps) from full initial
    /// displacements `u0` (m, rad) and velocities `v0` (m/s, rad/s); prescribed DOFs take
    /// theirs from `excitation` instead. Calls `observe(step, u, v, a)` with full vectors at
    /// t = 0 and after every converged step (each sub-step of a cut step too). Errors:
    /// [`CoreError::TransientNoConvergence`] when a step fails even cut `max_cuts` times; length
    /// and value errors of the inputs.
    #[allow(clippy::too_many_arguments)]
    pub fn run<E: Element, F: FnMut(&TransientStep, &[f64], &[f64], &[f64])>(
        &mut self,
        assembler: &Assembler,
        elements: &[E],
        excitation: &Excitation,
        u0: &[f64],
        v0: &[f64],
        t_end: f64,
        mut observe: F,
    ) -> Result<TransientRunSummary, CoreError> {
        let dt = self.settings.dt;
        let n_steps = steps_to(t_end, dt)?;
        check_run(self.dofs.len(), self.constrained.len(), excitation, u0, v0)?;
        check_len("elements", elements.len(), self.offsets.len() - 1)?;
        let mut run = Run::new(self, assembler, excitation);
        run.start(elements, u0, v0)?;
        observe(&TransientStep::default(), &run.now.u, &run.now.v, &run.now.a);
        let mut summary = TransientRunSummary::default();
        let max_cuts = run.solver.settings.max_cuts;
        let mut t = 0.0;
        for step in 1..=n_steps {
            let t_step = step as f64 * dt;
            let (mut h, mut cuts) = (dt, 0);
            while t < t_step {
                // No sliver of a sub-step at the end of the nominal one.
                let t1 = if t + h > t_step - 1e-9 * dt { t_step } else { t + h };
                match run.step(elements, t1, t1 - t) {
                    Ok(done) => {
                        t = t1;
                        run.accept();
                        observe(&TransientStep { time: t, dt: done.dt, ..done }, &run.now.u, &run.now.v, &run.now.a);
                        summary.steps += 1;
                        summary.iterations += done.iterations;
                        summary.max_residual = summary.max_residual.max(done.residual);
                    }
                    Err(_) if cuts < max_cuts => {
                        if cuts == 0 {
                            summary.cut_steps += 1;
                        }
                        cuts += 1;
                        h /= 2.0;
                    }
                    Err(reason) => {
                        return Err(CoreError::TransientNoConvergence { time: t, attempted: t1, cuts, reason });
                    }
                }
            }
        }
        Ok(summary)
    }
}

/// Full vectors at one time: displacements, velocities, accelerations, external forces.
#[derive(Clone)]
struct State {
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    f: Vec<f64>,
    /// C v + f_int(u), N (the part of the residual HHT weights by α at the step's start).
    cf: Vec<f64>,
}

impl State {
    fn zeros(n: usize) -> Self {
        let z = vec![0.0; n];
        Self { u: z.clone(), v: z.clone(), a: z.clone(), f: z.clone(), cf: z }
    }
}

/// The buffers of one run: the converged state `old`, the iterate `now`, the evaluation at
/// `now`, the effective tangent (full and reduced), the residual and scratch.
struct Run<'s> {
    solver: &'s mut NonlinearTransientSolver,
    assembler: &'s Assembler,
    excitation: &'s Excitation,
    old: State,
    now: State,
    eval: Evaluation,
    k_full: Vec<f64>,
    k_reduced: Vec<f64>,
    r: Vec<f64>,
    rhs: Vec<f64>,
    ma: Vec<f64>,
}

fn norm(v: impl Iterator<Item = f64>) -> f64 {
    v.map(|x| x * x).sum::<f64>().sqrt()
}

impl<'s> Run<'s> {
    fn new(solver: &'s mut NonlinearTransientSolver, assembler: &'s Assembler, excitation: &'s Excitation) -> Self {
        let n = solver.dofs.len();
        let nf = solver.free.len();
        let eval = Evaluation::new(assembler, n, solver.element_rows.len());
        let nnz_reduced = solver.elimination.pattern().nnz();
        Self {
            solver,
            assembler,
            excitation,
            old: State::zeros(n),
            now: State::zeros(n),
            eval,
            k_full: assembler.zero_values(),
            k_reduced: vec![0.0; nnz_reduced],
            r: vec![0.0; n],
            rhs: vec![0.0; nf],
            ma: vec![0.0; n],
        }
    }

    /// External forces and the prescribed motion at time `t` into `now`.
    fn forcing(&mut self, t: f64) {
        self.now.f.fill(0.0);
        for &(i, amp, h) in &self.excitation.forces {
            self.now.f[i] += amp * h.eval(t).0;
        }
        for (&i, &(amp, h)) in self.solver.constrained.iter().zip(&self.excitation.prescribed) {
            let (h0, h1, h2) = h.eval(t);
            (self.now.u[i], self.now.v[i], self.now.a[i]) = (amp * h0, amp * h1, amp * h2);
        }
    }

    fn evaluate<E: Element>(&mut self, elements: &[E]) -> Result<(), String> {
        let s = &*self.solver;
        evaluate_into((&s.element_rows, &s.offsets), elements, self.assembler, &self.now.u, &mut self.eval)
    }

    /// C v + f_int at `now` into `now.cf` (after an evaluation).
    fn damping_and_internal(&mut self) {
        self.assembler.pattern().mul_vec_into(&self.solver.c, &self.now.v, &mut self.now.cf);
        self.now.cf.iter_mut().zip(&self.eval.f_int).for_each(|(x, f)| *x += f);
    }

    /// The initial state and its acceleration on the free DOFs with mass.
    fn start<E: Element>(&mut self, elements: &[E], u0: &[f64], v0: &[f64]) -> Result<(), CoreError> {
        for &i in &self.solver.free {
            (self.now.u[i], self.now.v[i]) = (u0[i], v0[i]);
        }
        self.forcing(0.0);
        self.evaluate(elements)
            .map_err(|message| CoreError::InvalidAnalysis { message: format!("at the initial state: {message}") })?;
        self.damping_and_internal();
        // M a₀ = f − C v − f_int − M_fp a_p on the free rows (a holds only a_p here).
        self.assembler.pattern().mul_vec_into(&self.solver.m, &self.now.a, &mut self.ma);
        let s = &*self.solver;
        for (b, &i) in self.rhs.iter_mut().zip(&s.free) {
            *b = self.now.f[i] - self.now.cf[i] - self.ma[i];
        }
        let a = initial_acceleration(s.elimination.pattern(), &s.mr, &self.rhs, |r| s.dofs[s.free[r]])?;
        for (&i, ai) in s.free.iter().zip(a) {
            self.now.a[i] = ai;
        }
        self.accept();
        Ok(())
    }

    /// Makes the iterate the converged state.
    fn accept(&mut self) {
        std::mem::swap(&mut self.old, &mut self.now);
        self.now.clone_from(&self.old);
    }

    /// Newmark velocities and accelerations of the free DOFs of `now` from `old`, step `h` (s).
    fn kinematics(&mut self, h: f64) {
        let (beta, gamma) = (self.solver.beta, self.solver.gamma);
        let (a0, a2, a3) = (1.0 / (beta * h * h), 1.0 / (beta * h), 0.5 / beta - 1.0);
        let (old, now) = (&self.old, &mut self.now);
        for &i in &self.solver.free {
            let acc = a0 * (now.u[i] - old.u[i]) - a2 * old.v[i] - a3 * old.a[i];
            now.v[i] = old.v[i] + h * ((1.0 - gamma) * old.a[i] + gamma * acc);
            now.a[i] = acc;
        }
    }

    /// The HHT residual at `now` into `r` (full), after `evaluate` and `kinematics`; returns
    /// (‖r‖ on the free DOFs, the scale max(‖M a‖, ‖C v‖, ‖f_int‖, ‖f‖)).
    fn residual(&mut self) -> (f64, f64) {
        let alpha = self.solver.alpha;
        let w = 1.0 - alpha;
        self.damping_and_internal();
        self.assembler.pattern().mul_vec_into(&self.solver.m, &self.now.a, &mut self.ma);
        let (old, now) = (&self.old, &self.now);
        for i in 0..self.r.len() {
            self.r[i] = w * now.f[i] + alpha * old.f[i] - self.ma[i] - w * now.cf[i] - alpha * old.cf[i];
        }
        let f_int = &self.eval.f_int;
        let scale = [
            norm(self.ma.iter().copied()),
            norm(now.cf.iter().zip(f_int).map(|(cf, f)| cf - f)),
            norm(f_int.iter().copied()),
            norm(now.f.iter().copied()),
        ]
        .into_iter()
        .fold(0.0, f64::max);
        (norm(self.solver.free.iter().map(|&i| self.r[i])), scale)
    }

    /// Factors K̂ = a₀ M + (1 − α)(a₁ C + K_t) for step `h` (s); returns max|K̂|.
    fn factor(&mut self, h: f64) -> Result<f64, String> {
        let s = &mut *self.solver;
        let (a0, a1, w) = (1.0 / (s.beta * h * h), s.gamma / (s.beta * h), 1.0 - s.alpha);
        let mut k_max = 0.0f64;
        for (((k, &m), &c), &kt) in self.k_full.iter_mut().zip(&s.m).zip(&s.c).zip(&self.eval.k) {
            *k = a0 * m + w * (a1 * c + kt);
            k_max = k_max.max(k.abs());
        }
        s.elimination.reduce_matrix_into(&self.k_full, &mut self.k_reduced);
        s.cholesky.factor(&self.k_reduced).map_err(|e| {
            let row = match e {
                FactorError::NotPositiveDefinite { row } | FactorError::Inaccurate { row, .. } => row,
            };
            let at = row.map(|r| format!(" near {}", s.dofs[s.free[r]])).unwrap_or_default();
            format!("the effective tangent a0 M + a1 C + K_t could not be factored{at} ({e:?})")
        })?;
        Ok(k_max)
    }

    /// Newton iterations from `old` to time `t1` with step `h` (s): the converged step's
    /// record, or why it failed. `now` holds the iterate.
    fn step<E: Element>(&mut self, elements: &[E], t1: f64, h: f64) -> Result<TransientStep, String> {
        let set = self.solver.settings;
        self.now.clone_from(&self.old);
        self.forcing(t1);
        self.kinematics(h);
        self.evaluate(elements)?;
        self.residual();
        for it in 1..=set.max_iterations {
            let k_max = self.factor(h)?;
            let s = &*self.solver;
            for (b, &i) in self.rhs.iter_mut().zip(&s.free) {
                *b = self.r[i];
            }
            self.solver.cholesky.solve_in_place(&mut self.rhs);
            for (&i, &d) in self.solver.free.iter().zip(&self.rhs) {
                self.now.u[i] += d;
            }
            self.kinematics(h);
            self.evaluate(elements)?;
            let (residual, scale) = self.residual();
            let increment = norm(self.rhs.iter().copied());
            let size = norm(self.now.u.iter().copied());
            if !(residual.is_finite() && increment.is_finite() && size.is_finite()) {
                return Err(format!("the state became non-finite at iteration {it}"));
            }
            let floor = ROUNDING_FLOOR * f64::EPSILON * k_max * size;
            if residual <= set.residual_tolerance * scale + floor && increment <= set.increment_tolerance * size {
                let residual = if scale > 0.0 { residual / scale } else { 0.0 };
                return Ok(TransientStep { time: t1, dt: h, iterations: it, residual });
            }
        }
        Err(format!("no convergence in {} Newton iterations", set.max_iterations))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dof::{DofKind, NodeId};
    use crate::element::{MassLumping, MatrixKind};
    use crate::transient::{TimeFunction, TransientSolver};

    /// A linear link between two Uy DOFs: spring k (N/m), dashpot c (N·s/m), mass m (kg) lumped
    /// half on each node.
    struct Link {
        dofs: [Dof; 2],
        k: f64,
        c: f64,
        m: f64,
    }

    impl Element for Link {
        fn dofs(&self) -> &[Dof] {
            &self.dofs
        }
        fn stiffness_into(&self, k: &mut [f64]) {
            k.copy_from_slice(&[self.k, -self.k, -self.k, self.k]);
        }
        fn mass_into(&self, m: &mut [f64], _: MassLumping) {
            m.copy_from_slice(&[0.5 * self.m, 0.0, 0.0, 0.5 * self.m]);
        }
        fn damping_into(&self, c: &mut [f64]) {
            c.copy_from_slice(&[self.c, -self.c, -self.c, self.c]);
        }
    }

    fn chain() -> (DofMap, Assembler, Vec<Link>) {
        let uy = |n| Dof::new(NodeId(n), DofKind::Uy);
        let e: Vec<Link> = (0..4)
            .map(|i| Link { dofs: [uy(i), uy(i + 1)], k: 100.0 * (i + 1) as f64, c: 0.3, m: 1.0 + 0.5 * i as f64 })
            .collect();
        let map = DofMap::from_elements(&e);
        let asm = Assembler::try_new(&map, &e).unwrap();
        (map, asm, e)
    }

    /// Linear elements: one Newton iteration solves each step exactly, so both integrators
    /// reproduce the linear [`TransientSolver`] — the same equations in another arrangement
    /// (full vectors instead of the K_fp, C_fp, M_fp forcing) — to rounding. 1e-10 of the
    /// largest displacement allows the convergence test's 1e-12 increment tolerance plus
    /// rounding accumulated over 400 steps.
    #[test]
    fn linear_elements_reproduce_the_linear_transient_solver() {
        let (map, asm, e) = chain();
        let k = asm.assemble(&e, MatrixKind::Stiffness).unwrap();
        let m = asm.assemble(&e, MatrixKind::Mass(MassLumping::Lumped)).unwrap();
        let c = asm.assemble(&e, MatrixKind::Damping).unwrap();
        let base = [e[0].dofs[0]];
        let excitation = Excitation {
            forces: vec![(4, 2.0, TimeFunction::RampHold { ramp: 0.05 }), (2, -1.0, TimeFunction::Constant)],
            prescribed: vec![(0.01, TimeFunction::Sine { frequency: 7.0, phase: 0.3 })],
        };
        let (u0, v0) = ([0.0, 1e-3, -2e-3, 0.0, 5e-3], [0.0, 0.0, 0.1, -0.05, 0.0]);
        for integrator in [Integrator::AverageAcceleration, Integrator::Hht { alpha: 0.1 }] {
            let dt = 1e-3;
            let mut linear = TransientSolver::try_new(&map, asm.pattern(), &base, &k, &m, &c, integrator, dt).unwrap();
            let mut reference = Vec::new();
            linear.run(&excitation, &u0, &v0, 0.4, |_, u, v, _| reference.push((u.to_vec(), v.to_vec()))).unwrap();
            let settings = NonlinearTransientSettings {
                residual_tolerance: 1e-12,
                increment_tolerance: 1e-12,
                ..NonlinearTransientSettings::new(integrator, dt)
            };
            let mut solver = NonlinearTransientSolver::try_new(&map, &asm, &e, &base, &m, &c, settings).unwrap();
            let mut history = Vec::new();
            let summary = solver
                .run(&asm, &e, &excitation, &u0, &v0, 0.4, |s, u, v, _| history.push((s.time, u.to_vec(), v.to_vec())))
                .unwrap();
            assert_eq!(history.len(), reference.len());
            assert_eq!(summary.cut_steps, 0);
            let u_max = reference.iter().flat_map(|(u, _)| u.iter()).fold(0.0f64, |a, b| a.max(b.abs()));
            let v_max = reference.iter().flat_map(|(_, v)| v.iter()).fold(0.0f64, |a, b| a.max(b.abs()));
            for ((t, u, v), (ur, vr)) in history.iter().zip(&reference) {
                for i in 0..5 {
                    assert!(
                        (u[i] - ur[i]).abs() < 1e-10 * u_max,
                        "{integrator:?} t = {t} u[{i}]: {} vs {}",
                        u[i],
                        ur[i]
                    );
                    assert!(
                        (v[i] - vr[i]).abs() < 1e-10 * v_max,
                        "{integrator:?} t = {t} v[{i}]: {} vs {}",
                        v[i],
                        vr[i]
                    );
                }
            }
        }
    }

    /// A softening spring f = k u − c u³ (1 kg) pushed by a constant force beyond its peak
    /// force 2k/3 √(k/3c) has no equilibrium to oscillate about: it accelerates away, the
    /// effective tangent a₀ m + k − 3c u² turns negative and the run stops, naming a time
    /// before the blow-up rather than returning non-finite states.
    #[test]
    fn a_failed_step_names_the_last_converged_time() {
        struct Softening([Dof; 1]);
        impl Element for Softening {
            fn dofs(&self) -> &[Dof] {
                &self.0
            }
            fn stiffness_into(&self, k: &mut [f64]) {
                k[0] = 100.0;
            }
            fn mass_into(&self, m: &mut [f64], _: MassLumping) {
                m[0] = 1.0;
            }
            fn internal_force_into(&self, u: &[f64], f: &mut [f64]) {
                f[0] = 100.0 * u[0] - 100.0 * u[0].powi(3);
            }
            fn tangent_into(&self, u: &[f64], k: &mut [f64]) {
                k[0] = 100.0 - 300.0 * u[0] * u[0];
            }
        }
        let e = [Softening([Dof::new(NodeId(0), DofKind::Ux)])];
        let map = DofMap::from_elements(&e);
        let asm = Assembler::try_new(&map, &e).unwrap();
        let m = asm.assemble(&e, MatrixKind::Mass(MassLumping::Consistent)).unwrap();
        let c = vec![0.0; m.len()];
        let settings =
            NonlinearTransientSettings { max_cuts: 4, ..NonlinearTransientSettings::new(Default::default(), 0.01) };
        let mut solver = NonlinearTransientSolver::try_new(&map, &asm, &e, &[], &m, &c, settings).unwrap();
        // Peak force 2·100/3·√(1/3) = 38.5 N; push with 60 N.
        let excitation = Excitation { forces: vec![(0, 60.0, TimeFunction::Constant)], prescribed: vec![] };
        let mut last = (0.0, 0.0);
        let err =
            solver.run(&asm, &e, &excitation, &[0.0], &[0.0], 10.0, |s, u, _, _| last = (s.time, u[0])).unwrap_err();
        match err {
            CoreError::TransientNoConvergence { time, attempted, cuts, .. } => {
                assert_eq!(time, last.0, "the error names the last observed step");
                assert!(
                    time > 0.0 && attempted > time && attempted - time <= 0.01 / 16.0 * 1.000001,
                    "{time} {attempted}"
                );
                assert_eq!(cuts, 4);
                assert!(last.1.is_finite() && last.1 > 0.5, "it got past the peak at u = 0.577: {last:?}");
            }
            other => panic!("{other:?}"),
        }
        assert!(err.to_string().contains("stopped at t = "), "{err}");
    }

    #[test]
    fn bad_settings_are_refused() {
        let (map, asm, e) = chain();
        let m = asm.assemble(&e, MatrixKind::Mass(MassLumping::Lumped)).unwrap();
        let c = asm.assemble(&e, MatrixKind::Damping).unwrap();
        let good = NonlinearTransientSettings::new(Integrator::AverageAcceleration, 1e-3);
        for bad in [
            NonlinearTransientSettings { dt: -1.0, ..good },
            NonlinearTransientSettings { max_iterations: 0, ..good },
            NonlinearTransientSettings { residual_tolerance: 0.0, ..good },
            NonlinearTransientSettings { integrator: Integrator::Hht { alpha: 0.5 }, ..good },
        ] {
            let err = NonlinearTransientSolver::try_new(&map, &asm, &e, &[], &m, &c, bad).unwrap_err();
            assert!(matches!(err, CoreError::InvalidAnalysis { .. }), "{err}");
        }
    }
}
