//! Nonlinear static analysis: Newton–Raphson along a load path, under load or displacement
//! control, with automatic step cutting.
//!
//! The structure is in equilibrium when its internal forces balance the loads,
//! f_int(u) = λ f, where f is the reference load vector (the model's loads), λ the load factor
//! and u the total displacements from the reference configuration (rotations as total angles,
//! never wrapped). Elements supply f_int and its tangent K_t = ∂f_int/∂u through
//! [`Element::internal_force_into`] and [`Element::tangent_into`]; linear elements give K u and
//! K. A path parameter t runs from 0 to 1 in increments: under [`Control::Load`] λ = t; under
//! [`Control::Displacement`] one DOF is driven to t times its target and λ is an unknown, so
//! the path can pass limit points where the load falls (snap-through). Prescribed values of
//! the constraints are t times their values in both.
//!
//! Each increment iterates K_t δu = λ f − f_int(u) with the constraints eliminated exactly (a
//! penalty would leave a residual of the size of its β), the controlled DOF too under
//! displacement control (the bordered system is solved by two solves with the same tangent:
//! δu = δu_R + δλ δu_F, δλ from the controlled row). The tangent is factored by Cholesky, so
//! it must be positive definite on the free DOFs: on a stable branch it is; where it is not
//! (a limit point under load control) the increment fails.
//!
//! # Convergence test
//!
//! After each iteration, with r = λ f − f_int(u) on the free DOFs (Euclidean norms over DOFs
//! of mixed units, N and N·m, m and rad, as in most codes: models in SI with lengths of order
//! 1 m weigh them alike):
//!
//! - residual: ‖r‖ ≤ `residual_tolerance` · max(‖λ f‖, ‖f_int(u)‖) (f_int over all DOFs, so a
//!   structure driven by prescribed motions is measured against its reactions), and
//! - increment: ‖δu‖ ≤ `increment_tolerance` · ‖u‖.
//!
//! Both must hold. The residual test allows in addition the rounding level of the internal
//! forces, [`ROUNDING_FLOOR`] · ε · max|K_t| · ‖u‖: the displacements are stored to relative
//! precision ε, so a stiff element's force is known only to about its stiffness times ε‖u‖
//! (a slender beam bent through a large angle: EA/h · ε‖u‖, far above the bending forces'
//! 1e-8). Below that level the residual is noise and the increment test decides. An increment that has not converged after `max_iterations`, or whose state
//! is not finite, or whose tangent cannot be factored, is halved and retried from the last
//! converged state, down to the initial step halved `max_cuts` times; after a converged
//! increment that took at most a quarter of `max_iterations` the step doubles back towards its
//! initial size. When the smallest step fails too the error ([`CoreError::NoConvergence`])
//! names the last converged load factor.

use crate::assembly::Assembler;
use crate::constraints::ConstraintMethod;
use crate::dof::Dof;
use crate::element::{Element, MatrixKind};
use crate::error::CoreError;
use crate::numbering::DofMap;
use crate::solve::{StaticSolution, StaticSolver};

/// What drives the load path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Control {
    /// The load factor follows the path parameter: λ = t, loads λ f.
    Load,
    /// The DOF with equation index `dof` (free: not constrained) is driven to t · `target` (m
    /// or rad, non-zero); the load factor λ of the reference loads is found at each step, and
    /// may fall (past a limit point) or change sign.
    Displacement {
        /// Equation index of the controlled DOF.
        dof: usize,
        /// Its value at the end of the path, in m or rad.
        target: f64,
    },
}

/// The residual test's rounding allowance, in units of ε · max|K_t| · ‖u‖.
pub const ROUNDING_FLOOR: f64 = 100.0;

/// Settings of a nonlinear static analysis (see the module documentation for the test).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonlinearSettings {
    /// Number of equal increments of the path parameter from 0 to 1 (≥ 1).
    pub steps: usize,
    /// Newton iterations allowed per increment before it is cut (≥ 1).
    pub max_iterations: usize,
    /// Relative residual tolerance (> 0, dimensionless).
    pub residual_tolerance: f64,
    /// Relative displacement-increment tolerance (> 0, dimensionless).
    pub increment_tolerance: f64,
    /// How many times the initial step may be halved (the smallest step is 2^-max_cuts of it).
    pub max_cuts: usize,
    /// Load or displacement control.
    pub control: Control,
}

impl Default for NonlinearSettings {
    /// 10 steps, 25 iterations, tolerances 1e-8 (Newton's quadratic convergence usually
    /// lands far below them), 10 cuts (a step down to 1/1024 of its size), load control.
    fn default() -> Self {
        Self {
            steps: 10,
            max_iterations: 25,
            residual_tolerance: 1e-8,
            increment_tolerance: 1e-8,
            max_cuts: 10,
            control: Control::Load,
        }
    }
}

impl NonlinearSettings {
    /// Checks the settings (not the control DOF, which needs the model).
    pub fn validate(&self) -> Result<(), CoreError> {
        let bad = |message: String| Err(CoreError::InvalidAnalysis { message });
        if self.steps == 0 || self.steps > 1_000_000 {
            return bad(format!("steps = {} is invalid; give 1 to 1000000 load steps", self.steps));
        }
        if self.max_iterations == 0 || self.max_iterations > 10_000 {
            return bad(format!("max_iterations = {} is invalid; give 1 to 10000", self.max_iterations));
        }
        if self.max_cuts > 60 {
            return bad(format!("max_cuts = {} is invalid; give at most 60 (a step of 2^-60)", self.max_cuts));
        }
        for (name, v) in [("tolerance", self.residual_tolerance), ("increment_tolerance", self.increment_tolerance)] {
            if !(v > 0.0 && v < 1.0) {
                return bad(format!(
                    "{name} = {v} is invalid; it must be in (0, 1), e.g. 1e-8",
                    v = crate::error::Compact(v)
                ));
            }
        }
        if let Control::Displacement { target, .. } = self.control
            && !(target.is_finite() && target != 0.0)
        {
            return bad(format!(
                "the controlled displacement's target {target} is invalid; it must be finite and non-zero"
            ));
        }
        Ok(())
    }
}

/// One converged increment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonlinearStep {
    /// Path parameter t reached (0 to 1).
    pub path: f64,
    /// Load factor λ (dimensionless; loads are λ times the reference loads).
    pub load_factor: f64,
    /// Newton iterations the increment took.
    pub iterations: usize,
    /// Its final relative residual ‖r‖ / max(‖λ f‖, ‖f_int‖).
    pub residual: f64,
}

/// The converged end of the path.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NonlinearSolution {
    /// Total displacements in equation order, in m or rad (rotations not wrapped).
    pub displacements: Vec<f64>,
    /// Reaction at each constrained DOF, f_int − λ f there (N or N·m), in the order given.
    pub reactions: Vec<f64>,
    /// The final load factor λ.
    pub load_factor: f64,
    /// Every converged increment, in order.
    pub steps: Vec<NonlinearStep>,
}

/// An element seen at a displacement state: its "stiffness" is its tangent there.
struct AtState<'a, E> {
    element: &'a E,
    u: &'a [f64],
}

impl<E: Element> Element for AtState<'_, E> {
    fn dofs(&self) -> &[Dof] {
        self.element.dofs()
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        self.element.tangent_into(self.u, k)
    }
}

/// The internal forces and tangent at one state (shared with the nonlinear transient solver).
pub(crate) struct Evaluation {
    /// Assembled internal forces f_int(u), N or N·m, equation order.
    pub(crate) f_int: Vec<f64>,
    /// Assembled tangent K_t(u), values on the assembler's pattern.
    pub(crate) k: Vec<f64>,
    local_u: Vec<f64>,
    local_f: Vec<f64>,
}

impl Evaluation {
    /// Buffers for `n` equations and `n_local` gathered element DOFs.
    pub(crate) fn new(assembler: &Assembler, n: usize, n_local: usize) -> Self {
        Self {
            f_int: vec![0.0; n],
            k: assembler.zero_values(),
            local_u: vec![0.0; n_local],
            local_f: vec![0.0; n_local],
        }
    }
}

/// The equation indices of each element's DOFs, concatenated, and where each element's part
/// starts (one more offset than elements).
pub(crate) fn element_rows<E: Element>(map: &DofMap, elements: &[E]) -> Result<(Vec<usize>, Vec<usize>), CoreError> {
    let mut rows = Vec::new();
    let mut offsets = vec![0];
    for e in elements {
        for &d in e.dofs() {
            rows.push(map.try_index(d)?);
        }
        offsets.push(rows.len());
    }
    Ok((rows, offsets))
}

/// Internal forces and tangent of `elements` (DOFs at `rows`, split at `offsets`) at `u` into
/// `eval`; a message when they are not finite or cannot be assembled.
pub(crate) fn evaluate_into<E: Element>(
    (rows, offsets): (&[usize], &[usize]),
    elements: &[E],
    assembler: &Assembler,
    u: &[f64],
    eval: &mut Evaluation,
) -> Result<(), String> {
    eval.f_int.fill(0.0);
    for (e, element) in elements.iter().enumerate() {
        let range = offsets[e]..offsets[e + 1];
        let element_rows = &rows[range.clone()];
        let (ul, fl) = (&mut eval.local_u[range.clone()], &mut eval.local_f[range]);
        ul.iter_mut().zip(element_rows).for_each(|(x, &i)| *x = u[i]);
        element.internal_force_into(ul, fl);
        for (&i, &f) in element_rows.iter().zip(fl.iter()) {
            eval.f_int[i] += f;
        }
    }
    if eval.f_int.iter().any(|v| !v.is_finite()) {
        return Err("the internal forces became non-finite".into());
    }
    let at: Vec<AtState<'_, E>> = elements
        .iter()
        .enumerate()
        .map(|(e, element)| AtState { element, u: &eval.local_u[offsets[e]..offsets[e + 1]] })
        .collect();
    assembler.assemble_into(&at, MatrixKind::Stiffness, &mut eval.k).map_err(|e| e.to_string())
}

/// Newton–Raphson nonlinear static analysis of a fixed set of elements under Dirichlet
/// constraints (eliminated exactly).
#[derive(Debug, Clone)]
pub struct NonlinearSolver {
    settings: NonlinearSettings,
    /// Equation indices of the constrained DOFs, in the order given.
    constrained: Vec<usize>,
    free: Vec<bool>,
    /// Equation indices of each element's DOFs and where its part of the gathered state starts.
    element_rows: Vec<usize>,
    offsets: Vec<usize>,
    solver: StaticSolver,
}

impl NonlinearSolver {
    /// Prepares the analysis of `elements` (numbered by `map`, assembled by `assembler`) with
    /// the DOFs `constrained` prescribed.
    pub fn try_new<E: Element>(
        map: &DofMap,
        assembler: &Assembler,
        elements: &[E],
        constrained: &[Dof],
        settings: NonlinearSettings,
    ) -> Result<Self, CoreError> {
        settings.validate()?;
        let constrained_rows = constrained.iter().map(|&d| map.try_index(d)).collect::<Result<Vec<_>, _>>()?;
        let mut free = vec![true; map.len()];
        constrained_rows.iter().for_each(|&i| free[i] = false);
        let mut held = constrained.to_vec();
        if let Control::Displacement { dof, .. } = settings.control {
            let Some(d) = map.dof(dof) else {
                return Err(CoreError::InvalidAnalysis {
                    message: format!("the controlled DOF index {dof} is out of range (the model has {})", map.len()),
                });
            };
            if !free[dof] {
                return Err(CoreError::InvalidAnalysis {
                    message: format!(
                        "the controlled DOF {d} is constrained; control a free DOF, or prescribe it and use load control"
                    ),
                });
            }
            held.push(d);
        }
        let mut solver = StaticSolver::try_new(map, assembler.pattern().clone(), &held, ConstraintMethod::Elimination)?;
        // A failed attempt is retried with a shorter step: its full diagnosis (a dense
        // eigen-analysis) was most of the time of a run that cuts steps, and is wanted for the
        // last attempt only (see `solve`).
        solver.set_diagnosis(false);
        let (element_rows, offsets) = element_rows(map, elements)?;
        Ok(Self { settings, constrained: constrained_rows, free, element_rows, offsets, solver })
    }

    /// Follows the path from the reference configuration (u = 0, λ = 0) to t = 1 for
    /// reference loads `loads` (N or N·m, equation order) and the constraints' final values
    /// `prescribed` (m or rad, in the order given), calling `on_step` with every converged
    /// increment and its displacements. Errors: [`CoreError::NoConvergence`] when the cuts run
    /// out; length and settings errors as [`StaticSolver::solve_into`].
    pub fn solve<E: Element>(
        &mut self,
        assembler: &Assembler,
        elements: &[E],
        loads: &[f64],
        prescribed: &[f64],
        on_step: &mut dyn FnMut(&NonlinearStep, &[f64]),
    ) -> Result<NonlinearSolution, CoreError> {
        let n = self.free.len();
        check_len("load vector", loads.len(), n)?;
        check_len("prescribed values", prescribed.len(), self.constrained.len())?;
        check_len("elements", elements.len(), self.offsets.len() - 1)?;
        if loads.iter().chain(prescribed).any(|v| !v.is_finite()) {
            return Err(CoreError::NonFinite { what: "the loads or prescribed values".into() });
        }
        if let Control::Displacement { .. } = self.settings.control
            && loads.iter().all(|&v| v == 0.0)
        {
            return Err(CoreError::InvalidAnalysis {
                message: "displacement control scales the reference loads to hold the controlled DOF: the model \
                          needs a non-zero load (e.g. 1 N on the controlled DOF)"
                    .into(),
            });
        }
        let mut eval = Evaluation::new(assembler, n, self.element_rows.len());
        let (mut u, mut lambda, mut t) = (vec![0.0; n], 0.0, 0.0);
        let step0 = 1.0 / self.settings.steps as f64;
        // The smallest step allowed: the initial one halved `max_cuts` times.
        let min_step = step0 / 2f64.powi(self.settings.max_cuts as i32);
        let mut dt = step0;
        let mut steps = Vec::new();
        while t < 1.0 {
            let mut t_new = t + dt;
            // No sliver of a last step.
            if t_new > 1.0 - 1e-9 * step0 {
                t_new = 1.0;
            }
            match self.increment(assembler, elements, loads, prescribed, (&u, lambda), t_new, &mut eval) {
                Ok((u_new, lambda_new, step)) => {
                    u = u_new;
                    lambda = lambda_new;
                    t = t_new;
                    let step = NonlinearStep { path: t, ..step };
                    on_step(&step, &u);
                    steps.push(step);
                    if step.iterations * 4 <= self.settings.max_iterations {
                        dt = (2.0 * dt).min(step0);
                    }
                }
                Err(reason) => {
                    if dt <= min_step * (1.0 + 1e-9) {
                        // The same attempt again, with the solver's diagnosis for the message
                        // (deterministic: it fails the same way).
                        self.solver.set_diagnosis(true);
                        let again =
                            self.increment(assembler, elements, loads, prescribed, (&u, lambda), t_new, &mut eval);
                        self.solver.set_diagnosis(false);
                        let reason = again.err().unwrap_or(reason);
                        return Err(CoreError::NoConvergence {
                            load_factor: lambda,
                            path: t,
                            attempted: t_new,
                            cuts: self.settings.max_cuts,
                            reason,
                        });
                    }
                    dt /= 2.0;
                }
            }
        }
        self.evaluate(elements, assembler, &u, &mut eval)
            .map_err(|reason| CoreError::InvalidAnalysis { message: reason })?;
        let reactions = self.constrained.iter().map(|&i| eval.f_int[i] - lambda * loads[i]).collect();
        Ok(NonlinearSolution { displacements: u, reactions, load_factor: lambda, steps })
    }

    /// Newton iterations from the converged `(u, λ)` to path parameter `t`: the new state and
    /// its step record, or why it failed.
    #[allow(clippy::too_many_arguments)]
    fn increment<E: Element>(
        &mut self,
        assembler: &Assembler,
        elements: &[E],
        loads: &[f64],
        prescribed: &[f64],
        (u0, lambda0): (&[f64], f64),
        t: f64,
        eval: &mut Evaluation,
    ) -> Result<(Vec<f64>, f64, NonlinearStep), String> {
        let s = self.settings;
        let mut u = u0.to_vec();
        let mut lambda = if s.control == Control::Load { t } else { lambda0 };
        let n = u.len();
        let mut r = vec![0.0; n];
        let (mut sol, mut sol_f) = (StaticSolution::default(), StaticSolution::default());
        let mut held = vec![0.0; self.constrained.len()];
        let zeros = vec![0.0; held.len() + 1];
        self.evaluate(elements, assembler, &u, eval)?;
        for it in 1..=s.max_iterations {
            held.clear();
            held.extend(self.constrained.iter().zip(prescribed).map(|(&i, &p)| t * p - u[i]));
            r.iter_mut().enumerate().for_each(|(i, ri)| *ri = lambda * loads[i] - eval.f_int[i]);
            let fail = |e: CoreError| format!("the tangent stiffness could not be factored: {e}");
            match s.control {
                Control::Load => self.solver.solve_into(&eval.k, &r, &held, &mut sol).map_err(fail)?,
                Control::Displacement { dof, target } => {
                    held.push(t * target - u[dof]);
                    self.solver.solve_into(&eval.k, &r, &held, &mut sol).map_err(fail)?;
                    self.solver.solve_into(&eval.k, loads, &zeros, &mut sol_f).map_err(fail)?;
                    let (r1, r2) = (sol.reactions[held.len() - 1], sol_f.reactions[held.len() - 1]);
                    let d_lambda = -r1 / r2;
                    if !d_lambda.is_finite() {
                        return Err("the reference loads do not move the controlled DOF".into());
                    }
                    lambda += d_lambda;
                    sol.displacements.iter_mut().zip(&sol_f.displacements).for_each(|(a, b)| *a += d_lambda * b);
                }
            }
            u.iter_mut().zip(&sol.displacements).for_each(|(a, b)| *a += b);
            self.evaluate(elements, assembler, &u, eval)?;
            let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
            let residual = norm(&mut (0..n).filter(|&i| self.free[i]).map(|i| lambda * loads[i] - eval.f_int[i]));
            let scale = norm(&mut loads.iter().map(|&f| lambda * f)).max(norm(&mut eval.f_int.iter().copied()));
            let increment = norm(&mut sol.displacements.iter().copied());
            let size = norm(&mut u.iter().copied());
            if !(residual.is_finite() && increment.is_finite() && lambda.is_finite()) {
                return Err(format!("the state became non-finite at iteration {it}"));
            }
            // The rounding level of f_int at a state stored in f64 (see the module doc).
            let k_max = eval.k.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let floor = ROUNDING_FLOOR * f64::EPSILON * k_max * size;
            if residual <= s.residual_tolerance * scale + floor && increment <= s.increment_tolerance * size {
                let residual = if scale > 0.0 { residual / scale } else { 0.0 };
                return Ok((u, lambda, NonlinearStep { path: t, load_factor: lambda, iterations: it, residual }));
            }
        }
        Err(format!("no convergence in {} iterations", s.max_iterations))
    }

    /// Internal forces and tangent at `u` into `eval`.
    fn evaluate<E: Element>(
        &self,
        elements: &[E],
        assembler: &Assembler,
        u: &[f64],
        eval: &mut Evaluation,
    ) -> Result<(), String> {
        evaluate_into((&self.element_rows, &self.offsets), elements, assembler, u, eval)
    }
}

pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), CoreError> {
    if got == expected { Ok(()) } else { Err(CoreError::LengthMismatch { what, got, expected }) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dof::{DofKind, NodeId};

    /// A spring between ground and one Ux DOF whose force is k u + c u³ (a hardening spring).
    struct Cubic {
        dofs: [Dof; 1],
        k: f64,
        c: f64,
    }

    impl Element for Cubic {
        fn dofs(&self) -> &[Dof] {
            &self.dofs
        }
        fn stiffness_into(&self, k: &mut [f64]) {
            k[0] = self.k;
        }
        fn internal_force_into(&self, u: &[f64], f: &mut [f64]) {
            f[0] = self.k * u[0] + self.c * u[0].powi(3);
        }
        fn tangent_into(&self, u: &[f64], k: &mut [f64]) {
            k[0] = self.k + 3.0 * self.c * u[0] * u[0];
        }
        fn is_nonlinear(&self) -> bool {
            true
        }
    }

    fn setup(settings: NonlinearSettings) -> (DofMap, Assembler, [Cubic; 1], NonlinearSolver) {
        let e = [Cubic { dofs: [Dof::new(NodeId(0), DofKind::Ux)], k: 2.0, c: 1.0 }];
        let map = DofMap::from_elements(&e);
        let asm = Assembler::try_new(&map, &e).unwrap();
        let s = NonlinearSolver::try_new(&map, &asm, &e, &[], settings).unwrap();
        (map, asm, e, s)
    }

    #[test]
    fn hardening_spring_reaches_the_root_of_its_cubic() {
        let (_, asm, e, mut s) = setup(NonlinearSettings::default());
        // 2u + u³ = 12 has the root u = 2.
        let sol = s.solve(&asm, &e, &[12.0], &[], &mut |_, _| ()).unwrap();
        assert!((sol.displacements[0] - 2.0).abs() < 1e-12, "{sol:?}");
        assert_eq!(sol.steps.len(), 10);
        assert!((sol.load_factor - 1.0).abs() == 0.0);
    }

    #[test]
    fn displacement_control_finds_the_load_factor() {
        let control = Control::Displacement { dof: 0, target: 3.0 };
        let (_, asm, e, mut s) = setup(NonlinearSettings { control, steps: 3, ..Default::default() });
        // u = 3 needs 2·3 + 27 = 33 N: λ = 33 for a 1 N reference load.
        let sol = s.solve(&asm, &e, &[1.0], &[], &mut |_, _| ()).unwrap();
        assert!((sol.load_factor - 33.0).abs() < 1e-10, "{sol:?}");
        assert!((sol.steps[0].load_factor - 3.0).abs() < 1e-10, "u = 1 needs 3 N");
    }

    #[test]
    fn the_last_failed_attempt_is_diagnosed_in_full() {
        // Two springs of force u³ have a zero tangent at u = 0: the first factorization fails at
        // its first pivot, every cut step fails the same way. The attempts run undiagnosed (the
        // pivot's DOF alone); the error must still carry the full diagnosis of the last one,
        // which names both DOFs of the two-dimensional mechanism.
        let dofs = [Dof::new(NodeId(0), DofKind::Ux), Dof::new(NodeId(1), DofKind::Ux)];
        let e = dofs.map(|d| Cubic { dofs: [d], k: 0.0, c: 1.0 });
        let map = DofMap::from_elements(&e);
        let asm = Assembler::try_new(&map, &e).unwrap();
        let settings = NonlinearSettings { max_cuts: 3, ..Default::default() };
        let mut s = NonlinearSolver::try_new(&map, &asm, &e, &[], settings).unwrap();
        match s.solve(&asm, &e, &[1.0, 1.0], &[], &mut |_, _| ()) {
            Err(CoreError::NoConvergence { reason, .. }) => {
                for d in dofs {
                    assert!(reason.contains(&d.to_string()), "{d} not named in: {reason}");
                }
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_softening_spring_past_its_peak_names_the_last_load_factor() {
        // f = 2u − u³ peaks at u = √(2/3), f = 1.0887; asking for 2 N cannot converge.
        let e = [Cubic { dofs: [Dof::new(NodeId(0), DofKind::Ux)], k: 2.0, c: -1.0 }];
        let map = DofMap::from_elements(&e);
        let asm = Assembler::try_new(&map, &e).unwrap();
        let mut s = NonlinearSolver::try_new(&map, &asm, &e, &[], NonlinearSettings::default()).unwrap();
        match s.solve(&asm, &e, &[2.0], &[], &mut |_, _| ()) {
            Err(CoreError::NoConvergence { load_factor, .. }) => {
                let peak = 2.0 * (2.0f64 / 3.0).sqrt() - (2.0f64 / 3.0).powf(1.5);
                assert!(load_factor * 2.0 <= peak && load_factor * 2.0 > peak - 0.1, "{load_factor}");
            }
            other => panic!("{other:?}"),
        }
    }
}
