//! Modal analysis: natural frequencies and mode shapes of the constrained system K φ = ω² M φ.
//!
//! The constrained DOFs are eliminated exactly (the same [`Elimination`] strategy as statics, so
//! the mass matrix passes through the same strategy as the stiffness). DOFs without mass (a
//! massless follicle wall, the rotations of a lumped-mass beam) are removed by static
//! condensation (Guyan 1965): with `m` the massive and `s` the massless free DOFs,
//!
//! ```text
//! K_c = K_mm − K_ms K_ss⁻¹ K_sm,   M_c = M_mm   (M_ms = M_ss = 0 for a positive semi-definite M),
//! ```
//!
//! which is exact because the massless DOFs carry no inertia force. faer 0.24 has no
//! symmetric-definite generalized eigensolver, so the condensed problem is reduced to a standard
//! one: M_c = L Lᵀ, C = L⁻¹ K_c L⁻ᵀ, C y = ω² y (`self_adjoint_eigen`), φ_m = L⁻ᵀ y,
//! φ_s = −K_ss⁻¹ K_sm φ_m. The modes are M-orthonormal: φᵢᵀ M φⱼ = δᵢⱼ.
//!
//! Dense O(n³) linear algebra: meant for the small systems of beam-and-spring models (n ≲ 2000).

use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::prelude::*;
use faer::{Mat, Par, Side};

use crate::assembly::SparsePattern;
use crate::constraints::{ConstraintStrategy, Elimination};
use crate::dof::{Dof, DofMap};
use crate::error::CoreError;

/// Natural frequencies and mode shapes, lowest first.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// Eigenvalues ω², in (rad/s)², ascending.
    pub eigenvalues: Vec<f64>,
    /// Natural frequencies f = ω / 2π, in Hz (0 for a rigid-body mode).
    pub frequencies_hz: Vec<f64>,
    /// Mode shapes on the full DOF numbering (constrained DOFs are zero), M-orthonormal
    /// (φᵢᵀ M φⱼ = δᵢⱼ), so entries are in m/√kg or rad/(√kg·m). The sign is chosen so that the
    /// largest-magnitude entry is positive.
    pub shapes: Vec<Vec<f64>>,
    /// Full equation indices of the free DOFs that carry no mass and were condensed out.
    pub massless: Vec<usize>,
}

/// Tolerance for the symmetry of the transformed matrix and for negative eigenvalues, relative
/// to the largest eigenvalue: a few hundred ulps of the O(n³) reduction. A more negative ω²
/// means K is indefinite (an input error, not rounding).
const NEGATIVE_EIGENVALUE_TOL: f64 = 1e-10;

fn sub(dense: &[Vec<f64>], rows: &[usize], cols: &[usize]) -> Mat<f64> {
    Mat::from_fn(rows.len(), cols.len(), |i, j| dense[rows[i]][cols[j]])
}

/// Computes the lowest `n_modes` modes of K φ = ω² M φ with the DOFs `constrained` held at zero.
///
/// `k` and `m` are value arrays on `pattern` (from one [`crate::Assembler`]). Returns fewer modes
/// if fewer free DOFs carry mass.
pub fn try_modes(
    map: &DofMap,
    pattern: &SparsePattern,
    constrained: &[Dof],
    k: &[f64],
    m: &[f64],
    n_modes: usize,
) -> Result<Modes, CoreError> {
    if n_modes == 0 {
        return Err(CoreError::InvalidAnalysis { message: "the number of modes must be at least 1".into() });
    }
    pattern.check_values(&[("stiffness", k), ("mass", m)])?;
    let elimination = Elimination::try_new(map, pattern, constrained)?;
    let reduced = elimination.pattern();
    let free = elimination.system_dofs().to_vec();
    let mut kr = vec![0.0; reduced.nnz()];
    let mut mr = vec![0.0; reduced.nnz()];
    elimination.reduce_matrix_into(k, &mut kr);
    elimination.reduce_matrix_into(m, &mut mr);
    let kd = reduced.to_dense(&kr);
    let md = reduced.to_dense(&mr);
    let nf = free.len();
    let negative: Vec<Dof> = (0..nf).filter(|&i| md[i][i] < 0.0).map(|i| map.dofs()[free[i]]).collect();
    if !negative.is_empty() {
        return Err(CoreError::IndefiniteMass { dofs: negative });
    }
    // Element mass matrices are positive semi-definite, so a zero diagonal means a zero row.
    let massive: Vec<usize> = (0..nf).filter(|&i| md[i][i] > 0.0).collect();
    let massless: Vec<usize> = (0..nf).filter(|&i| md[i][i] == 0.0).collect();
    if massive.is_empty() {
        return Err(CoreError::NoMass);
    }
    let dof_of = |rows: &[usize]| rows.iter().map(|&i| map.dofs()[free[i]]).collect::<Vec<_>>();

    // Static condensation of the massless DOFs.
    let mut kc = sub(&kd, &massive, &massive);
    let mut recover: Option<Mat<f64>> = None; // −K_ss⁻¹ K_sm
    if !massless.is_empty() {
        let kss = sub(&kd, &massless, &massless);
        let ksm = sub(&kd, &massless, &massive);
        let llt = kss.llt(Side::Lower).map_err(|_| CoreError::SingularSystem { dofs: dof_of(&massless) })?;
        let x = llt.solve(&ksm); // K_ss⁻¹ K_sm
        kc -= ksm.transpose() * &x;
        recover = Some(-x);
    }
    let mc = sub(&md, &massive, &massive);
    let l = mc.llt(Side::Lower).map_err(|_| CoreError::IndefiniteMass { dofs: dof_of(&massive) })?.L().to_owned();

    // C = L⁻¹ K_c L⁻ᵀ: X = L⁻¹ K_c, then C = L⁻¹ Xᵀ (K_c symmetric).
    solve_lower_triangular_in_place(l.as_ref(), kc.as_mut(), Par::Seq);
    let mut c = kc.transpose().to_owned();
    solve_lower_triangular_in_place(l.as_ref(), c.as_mut(), Par::Seq);
    let nm = massive.len();
    let sym = Mat::from_fn(nm, nm, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]));
    let eig = sym
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| CoreError::Backend(format!("symmetric eigen-decomposition failed: {e:?}")))?;
    let s = eig.S().column_vector();
    let largest = (0..nm).map(|i| s[i].abs()).fold(0.0_f64, f64::max);
    if nm > 0 && s[0] < -NEGATIVE_EIGENVALUE_TOL * largest {
        return Err(CoreError::InvalidAnalysis {
            message: format!(
                "the stiffness matrix is indefinite (ω² = {:.3e} (rad/s)² < 0); check for negative stiffnesses",
                s[0]
            ),
        });
    }
    let count = n_modes.min(nm);
    // φ_m = L⁻ᵀ y for the first `count` eigenvectors.
    let mut phi_m = eig.U().subcols(0, count).to_owned();
    solve_upper_triangular_in_place(l.transpose(), phi_m.as_mut(), Par::Seq);
    let phi_s = recover.as_ref().map(|r| r * &phi_m);

    let mut modes = Modes {
        eigenvalues: Vec::with_capacity(count),
        frequencies_hz: Vec::with_capacity(count),
        shapes: Vec::with_capacity(count),
        massless: massless.iter().map(|&i| free[i]).collect(),
    };
    for j in 0..count {
        let w2 = s[j].max(0.0);
        let mut shape = vec![0.0; map.len()];
        for (r, &i) in massive.iter().enumerate() {
            shape[free[i]] = phi_m[(r, j)];
        }
        if let Some(ps) = &phi_s {
            for (r, &i) in massless.iter().enumerate() {
                shape[free[i]] = ps[(r, j)];
            }
        }
        let peak = shape.iter().copied().fold(0.0_f64, |a, v| if v.abs() > a.abs() { v } else { a });
        if peak < 0.0 {
            shape.iter_mut().for_each(|v| *v = 0.0 - *v); // 0 − v keeps constrained zeros at +0
        }
        modes.eigenvalues.push(w2);
        modes.frequencies_hz.push(w2.sqrt() / (2.0 * std::f64::consts::PI));
        modes.shapes.push(shape);
    }
    Ok(modes)
}
