//! Dynamic analyses of a model (modal and transient) on the same elements and numbering as
//! statics.
//!
//! K, M and C are assembled on the model's one sparsity pattern; Rayleigh damping from the
//! model's `dynamics` section adds α M + β K to the dashpots' C. Constraints are eliminated
//! exactly. Prescribed DOFs follow u_p(t) = ū·h(t), with ū the constraint's `value` (what
//! `solve` uses: the held value of a ramp) and h its `time` history; their velocity and
//! acceleration are the analytic derivatives of h (see [`fem_core::TimeFunction`]). Transient
//! runs start from rest, u = v = 0, which is the equilibrium when all histories start at 0.
//!
//! ```
//! use fem_model::{Model, dynamics};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/examples/cantilever.ron");
//! let model = Model::from_file(path).unwrap();
//! let values = model.evaluate(&[]).unwrap();
//! let (_, modes) = dynamics::modal(&model, &values, 3).unwrap();
//! assert!(modes.frequencies_hz[0] > 0.0 && modes.frequencies_hz[1] > modes.frequencies_hz[0]);
//! ```

use fem_core::{Dof, Excitation, Integrator, MatrixKind, Modes, TransientSolver, try_modes};

use crate::error::ModelError;
use crate::model::{DynamicData, Instance, Model};
use crate::nonlinear::NonlinearElement;

/// The assembled matrices of one parameter point, as value arrays on the model's pattern.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicMatrices {
    /// Stiffness K (N/m, N, N·m per DOF pair).
    pub stiffness: Vec<f64>,
    /// Mass M (kg, kg·m, kg·m²).
    pub mass: Vec<f64>,
    /// Damping C = C_dashpots + α M + β K (N·s/m and the rotational counterparts).
    pub damping: Vec<f64>,
}

/// Builds the instance at `values` and assembles K, M and C.
pub fn matrices(model: &Model, values: &[f64]) -> Result<(Instance, DynamicData, DynamicMatrices), ModelError> {
    model.refuse_contacts("a modal or linear transient analysis")?;
    assemble(model, values)
}

/// [`matrices`] of any model, contacts or not: K of the model's elements (contacts add none;
/// the reference configuration's for the corotational ones), M and C as the linear analyses
/// use them (also the nonlinear transient's, [`crate::nonlinear_dynamics`]).
pub(crate) fn assemble(model: &Model, values: &[f64]) -> Result<(Instance, DynamicData, DynamicMatrices), ModelError> {
    let instance = model.instance(values)?;
    let data = model.dynamic_data(values)?;
    let asm = model.assembler();
    // The model's pattern holds the contacts too: they join as themselves (no mass or damping;
    // stiffness only where a pole starts penetrating), the elements as they are (linear).
    let contacts = crate::contacts::build_all(model, &instance)?;
    let elements: Vec<NonlinearElement> = instance
        .elements
        .iter()
        .map(NonlinearElement::Linear)
        .chain(contacts.into_iter().map(|c| NonlinearElement::Contact(Box::new(c))))
        .collect();
    let assemble = |kind| asm.assemble(&elements, kind).map_err(|e| model.core_error(e));
    let stiffness = assemble(MatrixKind::Stiffness)?;
    let mass = assemble(MatrixKind::Mass(data.lumping))?;
    let mut damping = assemble(MatrixKind::Damping)?;
    let (alpha, beta) = data.rayleigh;
    if alpha != 0.0 || beta != 0.0 {
        for ((c, m), k) in damping.iter_mut().zip(&mass).zip(&stiffness) {
            *c += alpha * m + beta * k;
        }
        if let Some(p) = damping.iter().position(|c| !c.is_finite()) {
            return Err(rayleigh_overflow(model, (alpha, beta), mass[p], stiffness[p]));
        }
    }
    Ok((instance, data, DynamicMatrices { stiffness, mass, damping }))
}

/// The error for Rayleigh damping α M + β K that overflows f64 at an entry with mass `m` and
/// stiffness `k`: names the coefficient whose product does.
fn rayleigh_overflow(model: &Model, (alpha, beta): (f64, f64), m: f64, k: f64) -> ModelError {
    let (field, coefficient, unit, other, value) = if (beta * k).abs() > (alpha * m).abs() {
        ("rayleigh_stiffness", beta, "s", "stiffness", k)
    } else {
        ("rayleigh_mass", alpha, "1/s", "mass", m)
    };
    model.invalid(
        format!("dynamics field {field}"),
        format!(
            "{field} = {} {unit} times a {other} entry of {} overflows f64 (above 1.8e308) in the damping C = \
             rayleigh_mass·M + rayleigh_stiffness·K; check the value (typical: rayleigh_mass ≈ 2ζω, \
             rayleigh_stiffness ≈ 2ζ/ω)",
            fem_core::Compact(coefficient),
            fem_core::Compact(value)
        ),
    )
}

pub(crate) fn constrained_dofs(model: &Model) -> Vec<Dof> {
    model.constraints().iter().map(|c| c.dof).collect()
}

/// The lowest `n_modes` natural frequencies and mode shapes at parameter `values`, with every
/// constrained DOF held at zero (eliminated) and massless DOFs condensed out. Shapes are on the
/// full numbering and M-orthonormal.
pub fn modal(model: &Model, values: &[f64], n_modes: usize) -> Result<(Instance, Modes), ModelError> {
    if n_modes == 0 {
        return Err(invalid_option(model, "--modes", "the number of modes must be at least 1".into()));
    }
    let (instance, _, mats) = matrices(model, values)?;
    let modes = try_modes(
        model.dof_map(),
        model.assembler().pattern(),
        &constrained_dofs(model),
        &mats.stiffness,
        &mats.mass,
        n_modes,
    )
    .map_err(|e| model.core_error(e))?;
    Ok((instance, modes))
}

pub(crate) fn invalid_option(model: &Model, option: &str, message: String) -> ModelError {
    ModelError::Invalid { path: model.path().to_string(), location: format!("option {option}"), message }
}

/// Time-stepping settings, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransientSettings {
    /// Time step Δt, in s.
    pub dt: f64,
    /// End time, in s (the run takes ⌈t_end/Δt⌉ steps).
    pub t_end: f64,
    /// Newmark average acceleration or HHT-α.
    pub integrator: Integrator,
}

/// Most time steps of one transient run (10⁸: about a minute of integration for the 20-DOF
/// model; the number is checked before anything is allocated).
pub const MAX_STEPS: usize = 100_000_000;

/// Most stored state values of one run (steps × DOFs; 5·10⁷ values = 400 MB): every step's
/// state is kept for the output tables and figures.
pub const MAX_STORED_VALUES: usize = 50_000_000;

impl TransientSettings {
    /// Checks Δt and t_end, naming the command-line option to fix.
    pub fn validate(&self, model: &Model) -> Result<(), ModelError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(invalid_option(
                model,
                "--dt",
                format!("the time step must be finite and > 0 s, got {}", self.dt),
            ));
        }
        if !(self.t_end.is_finite() && self.t_end >= self.dt) {
            return Err(invalid_option(
                model,
                "--t-end",
                format!(
                    "the end time must be finite and at least one time step (dt = {} s), got {} s",
                    self.dt, self.t_end
                ),
            ));
        }
        let steps = self.t_end / self.dt;
        if steps > MAX_STEPS as f64 {
            return Err(invalid_option(
                model,
                "--dt",
                format!(
                    "t_end / dt = {steps:.3e} steps exceed the limit of {MAX_STEPS}; use a larger --dt or a smaller --t-end"
                ),
            ));
        }
        let stored = (steps + 1.0) * model.dof_map().len() as f64;
        if stored > MAX_STORED_VALUES as f64 {
            return Err(invalid_option(
                model,
                "--t-end",
                format!(
                    "{steps:.3e} steps × {} DOFs = {stored:.3e} stored values exceed the limit of {MAX_STORED_VALUES} \
                     ({} MB); use fewer steps",
                    model.dof_map().len(),
                    MAX_STORED_VALUES * 8 / 1_000_000
                ),
            ));
        }
        if let Integrator::Hht { alpha } = self.integrator
            && !(0.0..=1.0 / 3.0).contains(&alpha)
        {
            return Err(invalid_option(
                model,
                "--hht",
                format!("α = {alpha} is out of range; use 0 ≤ α ≤ 1/3", alpha = fem_core::Compact(alpha)),
            ));
        }
        Ok(())
    }
}

/// The result of a transient run: every step's full displacement vector.
#[derive(Debug, Clone, PartialEq)]
pub struct TransientResult {
    /// The instance (parameter point) integrated.
    pub instance: Instance,
    /// Times t_k = k Δt, in s (t_0 = 0).
    pub t: Vec<f64>,
    /// Displacements at each time, full equation order, in m and rad.
    pub u: Vec<Vec<f64>>,
}

/// A prepared transient analysis: matrices assembled and the effective stiffness factored.
#[derive(Debug, Clone)]
pub struct Transient<'m> {
    model: &'m Model,
    instance: Instance,
    solver: TransientSolver,
    excitation: Excitation,
    settings: TransientSettings,
}

impl<'m> Transient<'m> {
    /// Assembles K, M, C at `values` and factors the effective stiffness for `settings.dt`.
    pub fn try_new(model: &'m Model, values: &[f64], settings: TransientSettings) -> Result<Self, ModelError> {
        settings.validate(model)?;
        let (instance, data, mats) = matrices(model, values)?;
        let solver = TransientSolver::try_new(
            model.dof_map(),
            model.assembler().pattern(),
            &constrained_dofs(model),
            &mats.stiffness,
            &mats.mass,
            &mats.damping,
            settings.integrator,
            settings.dt,
        )
        .map_err(|e| model.core_error(e))?;
        let excitation = Excitation {
            forces: data.forces.clone(),
            prescribed: instance.prescribed.iter().copied().zip(data.prescribed.iter().copied()).collect(),
        };
        Ok(Self { model, instance, solver, excitation, settings })
    }

    /// Integrates from rest, calling `observe(t, u, v, a)` (SI, full numbering) at t = 0 and
    /// after every step; returns the number of steps.
    pub fn run_with<F: FnMut(f64, &[f64], &[f64], &[f64])>(&mut self, observe: F) -> Result<usize, ModelError> {
        let n = self.model.dof_map().len();
        let zeros = vec![0.0; n];
        self.solver
            .run(&self.excitation, &zeros, &zeros, self.settings.t_end, observe)
            .map_err(|e| self.model.core_error(e))
    }

    /// Integrates from rest and keeps every step.
    pub fn run(mut self) -> Result<TransientResult, ModelError> {
        let mut t = Vec::new();
        let mut u = Vec::new();
        self.run_with(|time, disp, _, _| {
            t.push(time);
            u.push(disp.to_vec());
        })?;
        Ok(TransientResult { instance: self.instance, t, u })
    }
}

/// Runs a transient analysis at parameter `values` (see [`Transient`]).
pub fn transient(model: &Model, values: &[f64], settings: TransientSettings) -> Result<TransientResult, ModelError> {
    Transient::try_new(model, values, settings)?.run()
}
