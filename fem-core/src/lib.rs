//! # fem-core
//!
//! A small, model-agnostic finite-element core in three layers, each using only the ones below
//! it (and no module importing a module that imports it):
//!
//! 1. **Structure**: DOF numbering ([`DofMap`]), the [`Element`] interface, sparse assembly on a
//!    pattern built once ([`Assembler`], [`SparsePattern`]) and Dirichlet constraints as
//!    swappable strategies ([`Penalty`], [`Elimination`]).
//! 2. **Linear algebra** (`linalg`): factorizations of symmetric positive-definite matrices on a
//!    fixed pattern ([`CholeskySolver`] over a profile LDLᵀ backend, [`Skyline`], and faer's
//!    sparse Cholesky; a small dense Cholesky for Schur complements), and the mechanism check
//!    that decides whether a factor can be used (below). It knows matrices, not DOFs.
//! 3. **Analyses**: the static solve ([`StaticSolver`]), which for parameter sweeps can condense
//!    the system onto the few rows that change between solves ([`StaticSolver::set_varying`],
//!    module `condense`); modal analysis ([`try_modes`]); Newmark / HHT-α time integration
//!    ([`TransientSolver`]); nonlinear statics by Newton–Raphson along a load path under load or
//!    displacement control ([`NonlinearSolver`], on each element's internal forces and tangent,
//!    [`Element::internal_force_into`]); nonlinear transient analysis, Newmark / HHT-α with
//!    Newton iterations in every step ([`NonlinearTransientSolver`]). They turn a failed factorization into a [`CoreError`] naming DOFs.
//!
//! # The mechanism check
//!
//! Every factorization is followed by one step of inverse iteration, y = A⁻¹ D^½ w from a fixed
//! pseudo-random w, and the Jacobi-scaled Rayleigh quotient ρ = yᵀAy / yᵀDy (D = diag A). ρ is
//! an upper bound on the smallest eigenvalue of D^-½AD^-½, and falls to rounding level for a
//! singular A. Because a well-posed system's ρ can be tiny too (≈ 0.5 N⁻⁴ for a clamped
//! cantilever of N Hermite elements), ρ is not compared with a fixed number but with the rounding
//! noise of the same energy, ν = ε √(Σ (aᵢⱼyᵢyⱼ)²) / yᵀDy:
//!
//! - ρ ≥ [`MIN_SCALED_EIGENVALUE`] (1e-12, or more for huge patterns): accepted at once;
//! - otherwise solution and probe are refined with compensated residuals, ρ and ν recomputed in
//!   compensated arithmetic, and: ρ ≤ ν is a mechanism ([`CoreError::SingularSystem`]);
//!   ρ > [`ROUNDING_MARGIN`]·ν with a converged refinement is accepted (refined solution);
//!   anything else is too ill-conditioned for f64 to tell ([`CoreError::InaccurateFactorization`]).
//!
//! A failure next to coupled DOFs of one kind whose diagonal stiffnesses differ by more than
//! 1/[`STIFFNESS_RATIO_LIMIT`] (~1e13) is reported as [`CoreError::IllConditioned`] instead:
//! stiffnesses too far apart for f64, not a mechanism. In practice this accepts a clamped chain of 10⁴
//! Hermite beam elements (whose refined tip deflection matches PL³/3EI to rounding, where the
//! old absolute bound refused anything above ~850 elements as a mechanism) and still reports
//! pinned, hinged and floating chains of that size as mechanisms; from ~1.5·10⁴ elements f64
//! cannot resolve a beam's softest mode, and such systems are refused as too ill-conditioned.
//!
//! # Precision by need
//!
//! [`StaticSolver::solve_elements_into`] solves in f64 first; only when f64 reports
//! [`CoreError::InaccurateFactorization`] or a mechanism, [`CoreError::SingularSystem`] (which
//! must then be confirmed), and the profile backend is in use, does it assemble
//! the stiffness again in double-double ([`DoubleDouble`], ~32 digits, from each element's
//! [`Element::stiffness_extended_into`]) and repeat factorization, refinement and mechanism check
//! in that precision ([`StaticSolver::solve_extended_into`]). Models f64 resolves keep its speed
//! and its numbers bit for bit; a clamped chain of 10⁵ Hermite elements (scaled condition
//! ~2·10²⁰) then solves to rounding (measured 2e-16 at the tip), and pinned, hinged and floating
//! chains of that size are still mechanisms. The refinement's stagnation grows like N⁴ (3e-11 at
//! 10⁶ elements, which still solve to 2e-12) and passes its 1e-10 tolerance near 2·10⁶ elements;
//! beyond, double-double too reports [`CoreError::InaccurateFactorization`], naming
//! [`Precision::DoubleDouble`].
//!
//! Units are SI throughout: m, rad, N, N·m, Pa. The core knows nothing about any particular model.
//!
//! ```
//! use fem_core::{Assembler, ConstraintMethod, Dof, DofKind, DofMap, Element, NodeId, StaticSolver};
//!
//! /// A translational spring of stiffness `k` (N/m) between two Uy DOFs.
//! struct Spring { dofs: [Dof; 2], k: f64 }
//! impl Element for Spring {
//!     fn dofs(&self) -> &[Dof] { &self.dofs }
//!     fn stiffness_into(&self, m: &mut [f64]) { m.copy_from_slice(&[self.k, -self.k, -self.k, self.k]) }
//! }
//! let uy = |n| Dof::new(NodeId(n), DofKind::Uy);
//! // Two springs in series, 100 N/m and 300 N/m, the far end pulled to 1 mm.
//! let springs = [Spring { dofs: [uy(0), uy(1)], k: 100.0 }, Spring { dofs: [uy(1), uy(2)], k: 300.0 }];
//! let map = DofMap::from_elements(&springs);
//! let assembler = Assembler::try_new(&map, &springs).unwrap();
//! let k = assembler.assemble(&springs, fem_core::MatrixKind::Stiffness).unwrap();
//! let mut solver = StaticSolver::try_new(&map, assembler.pattern().clone(), &[uy(0), uy(2)],
//!     ConstraintMethod::Elimination).unwrap();
//! let sol = solver.solve(&k, &[0.0; 3], &[0.0, 1e-3]).unwrap();
//! // Series stiffness 75 N/m carries 0.075 N; the middle node moves 0.075/100 = 0.75 mm.
//! assert!((sol.displacements[1] - 0.75e-3).abs() < 1e-15);
//! assert!((sol.reactions[1] - 0.075).abs() < 1e-12);
//! ```

mod assembly;
mod condense;
mod constraints;
mod diagnosis;
mod dof;
mod element;
mod error;
mod linalg;
mod modal;
mod nonlinear;
mod nonlinear_transient;
mod numbering;
mod precision;
mod solve;
mod transient;

pub use assembly::{Assembler, SparsePattern};
pub use condense::MAX_CONDENSED_DOFS;
pub use constraints::{Constraint, ConstraintMethod, ConstraintStrategy, Elimination, Penalty};
pub use dof::{Dof, DofKind, NodeId};
pub use element::{Element, MassLumping, MatrixKind};
pub use error::{Compact, CoreError};
pub use linalg::{
    CholeskySolver, DENSE_DIAGNOSIS_LIMIT, FactorError, MIN_SCALED_EIGENVALUE, ROUNDING_MARGIN, STIFFNESS_RATIO_LIMIT,
    Skyline, mechanism_rows,
};
pub use modal::{MAX_MODAL_DOFS, Modes, try_modes};
pub use nonlinear::{Control, NonlinearSettings, NonlinearSolution, NonlinearSolver, NonlinearStep, ROUNDING_FLOOR};
pub use nonlinear_transient::{
    NonlinearTransientSettings, NonlinearTransientSolver, TransientRunSummary, TransientStep,
};
pub use numbering::DofMap;
pub use precision::{DoubleDouble, Precision};
pub use solve::{DIRECT_MIN_DOFS, OncePath, StaticSolution, StaticSolver};
pub use transient::{Excitation, Integrator, TimeFunction, TransientSolver};
