//! # fem-core
//!
//! A small, model-agnostic finite-element core: DOF numbering ([`DofMap`]), the [`Element`]
//! interface, sparse assembly on a pattern built once ([`Assembler`]), Dirichlet constraints as
//! swappable strategies ([`Penalty`], [`Elimination`]) and a sparse Cholesky solve with a cached
//! symbolic factorization ([`StaticSolver`]), which for parameter sweeps can condense the system
//! onto the few rows that change between solves ([`StaticSolver::set_varying`]); for dynamics,
//! modal analysis ([`try_modes`]) and Newmark / HHT-α time integration ([`TransientSolver`]) on
//! the same assembled K, M and C.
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
mod dof;
mod element;
mod error;
mod modal;
mod skyline;
mod solve;
mod transient;

pub use assembly::{Assembler, SparsePattern};
pub use condense::MAX_CONDENSED_DOFS;
pub use constraints::{Constraint, ConstraintMethod, ConstraintStrategy, Elimination, Penalty};
pub use dof::{Dof, DofKind, DofMap, NodeId};
pub use element::{Element, MassLumping, MatrixKind};
pub use error::CoreError;
pub use modal::{Modes, try_modes};
pub use skyline::Skyline;
pub use solve::{
    CholeskySolver, DENSE_DIAGNOSIS_LIMIT, FactorError, MIN_SCALED_EIGENVALUE, StaticSolution, StaticSolver,
    mechanism_rows,
};
pub use transient::{Excitation, Integrator, TimeFunction, TransientSolver};
