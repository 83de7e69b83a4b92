//! Modal analysis: natural frequencies and mode shapes of the constrained system K φ = ω² M φ.
//!
//! The constrained DOFs are eliminated exactly (the same [`Elimination`] strategy as statics, so
//! the mass matrix passes through the same strategy as the stiffness). DOFs without mass (a
//! massless stiff body, the rotations of a lumped-mass beam) are removed by static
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
use crate::dof::Dof;
use crate::error::CoreError;
use crate::numbering::DofMap;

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

/// The constrained system, reduced and split by mass: dense reduced K and M, the full
/// equation index of each free DOF, and which free DOFs carry mass.
struct Reduced {
    kd: Vec<Vec<f64>>,
    md: Vec<Vec<f64>>,
    free: Vec<usize>,
    massive: Vec<usize>,
    massless: Vec<usize>,
}

impl Reduced {
    fn try_new(
        map: &DofMap,
        pattern: &SparsePattern,
        constrained: &[Dof],
        k: &[f64],
        m: &[f64],
    ) -> Result<Self, CoreError> {
        let elimination = Elimination::try_new(map, pattern, constrained)?;
        let reduced = elimination.pattern();
        let free = elimination.system_dofs().to_vec();
        let mut kr = vec![0.0; reduced.nnz()];
        let mut mr = vec![0.0; reduced.nnz()];
        elimination.reduce_matrix_into(k, &mut kr);
        elimination.reduce_matrix_into(m, &mut mr);
        let (kd, md) = (reduced.to_dense(&kr), reduced.to_dense(&mr));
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
        Ok(Self { kd, md, free, massive, massless })
    }

    fn dofs_of(&self, map: &DofMap, rows: &[usize]) -> Vec<Dof> {
        rows.iter().map(|&i| map.dofs()[self.free[i]]).collect()
    }

    /// K_c = K_mm − K_ms K_ss⁻¹ K_sm and the recovery matrix −K_ss⁻¹ K_sm (none without
    /// massless DOFs).
    fn condensed_stiffness(&self, map: &DofMap) -> Result<(Mat<f64>, Option<Mat<f64>>), CoreError> {
        let mut kc = sub(&self.kd, &self.massive, &self.massive);
        if self.massless.is_empty() {
            return Ok((kc, None));
        }
        let kss = sub(&self.kd, &self.massless, &self.massless);
        let ksm = sub(&self.kd, &self.massless, &self.massive);
        let singular = |_| CoreError::SingularSystem { dofs: self.dofs_of(map, &self.massless) };
        let x = kss.llt(Side::Lower).map_err(singular)?.solve(&ksm); // K_ss⁻¹ K_sm
        kc -= ksm.transpose() * &x;
        Ok((kc, Some(-x)))
    }
}

/// The eigen-decomposition of C = L⁻¹ K_c L⁻ᵀ (M_c = L Lᵀ): its eigenvalues ω² (ascending)
/// and eigenvectors y (columns). Fails on an indefinite K.
fn standard_eigen(kc: Mat<f64>, l: &Mat<f64>) -> Result<(Vec<f64>, Mat<f64>), CoreError> {
    // C = L⁻¹ K_c L⁻ᵀ: X = L⁻¹ K_c, then C = L⁻¹ Xᵀ (K_c symmetric).
    let mut kc = kc;
    solve_lower_triangular_in_place(l.as_ref(), kc.as_mut(), Par::Seq);
    let mut c = kc.transpose().to_owned();
    solve_lower_triangular_in_place(l.as_ref(), c.as_mut(), Par::Seq);
    let nm = c.nrows();
    let sym = Mat::from_fn(nm, nm, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]));
    let eig = sym
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| CoreError::Backend(format!("symmetric eigen-decomposition failed: {e:?}")))?;
    let s = eig.S().column_vector();
    let values: Vec<f64> = (0..nm).map(|i| s[i]).collect();
    let largest = values.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if nm > 0 && values[0] < -NEGATIVE_EIGENVALUE_TOL * largest {
        return Err(CoreError::InvalidAnalysis {
            message: format!(
                "the stiffness matrix is indefinite (ω² = {:.3e} (rad/s)² < 0); check for negative stiffnesses",
                values[0]
            ),
        });
    }
    Ok((values, eig.U().to_owned()))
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
    let reduced = Reduced::try_new(map, pattern, constrained, k, m)?;
    // Static condensation of the massless DOFs.
    let (kc, recover) = reduced.condensed_stiffness(map)?;
    let mc = sub(&reduced.md, &reduced.massive, &reduced.massive);
    let indefinite = |_| CoreError::IndefiniteMass { dofs: reduced.dofs_of(map, &reduced.massive) };
    let l = mc.llt(Side::Lower).map_err(indefinite)?.L().to_owned();
    let (values, vectors) = standard_eigen(kc, &l)?;
    let count = n_modes.min(values.len());
    // φ_m = L⁻ᵀ y for the first `count` eigenvectors, φ_s = −K_ss⁻¹ K_sm φ_m.
    let mut phi_m = vectors.subcols(0, count).to_owned();
    solve_upper_triangular_in_place(l.transpose(), phi_m.as_mut(), Par::Seq);
    let phi_s = recover.as_ref().map(|r| r * &phi_m);
    let mut modes = Modes {
        eigenvalues: Vec::with_capacity(count),
        frequencies_hz: Vec::with_capacity(count),
        shapes: Vec::with_capacity(count),
        massless: reduced.massless.iter().map(|&i| reduced.free[i]).collect(),
    };
    for (j, &value) in values.iter().enumerate().take(count) {
        let w2 = value.max(0.0);
        modes.eigenvalues.push(w2);
        modes.frequencies_hz.push(w2.sqrt() / (2.0 * std::f64::consts::PI));
        modes.shapes.push(reduced.shape(map.len(), &phi_m, phi_s.as_ref(), j));
    }
    Ok(modes)
}

impl Reduced {
    /// Mode `j` on the full numbering from its massive and massless parts, signed so that its
    /// largest-magnitude entry is positive.
    fn shape(&self, n: usize, phi_m: &Mat<f64>, phi_s: Option<&Mat<f64>>, j: usize) -> Vec<f64> {
        let mut shape = vec![0.0; n];
        for (r, &i) in self.massive.iter().enumerate() {
            shape[self.free[i]] = phi_m[(r, j)];
        }
        if let Some(ps) = phi_s {
            for (r, &i) in self.massless.iter().enumerate() {
                shape[self.free[i]] = ps[(r, j)];
            }
        }
        let peak = shape.iter().copied().fold(0.0_f64, |a, v| if v.abs() > a.abs() { v } else { a });
        if peak < 0.0 {
            shape.iter_mut().for_each(|v| *v = 0.0 - *v); // 0 − v keeps constrained zeros at +0
        }
        shape
    }
}
