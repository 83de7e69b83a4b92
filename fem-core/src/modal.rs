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

use std::sync::Arc;

use crate::ROUNDING_MARGIN;
use crate::assembly::SparsePattern;
use crate::constraints::{ConstraintStrategy, Elimination};
use crate::dof::Dof;
use crate::error::CoreError;
use crate::linalg::compensated::{Rayleigh, rayleigh};
use crate::numbering::DofMap;
use crate::precision::Precision;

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

/// Most free DOFs a modal analysis takes. The reduction is dense: K, M, the shifted factor, the
/// transformed matrix and its eigenvectors are n × n f64 matrices (about 8 of them at the peak,
/// 8·8·n² bytes: 580 MB at n = 3000) and the eigen-decomposition costs ~10 n³ flops (two of them
/// for a model with rigid-body modes or a good shift; ~10 s at n = 3000 on one core). Above the
/// limit the analysis is refused before anything n × n is allocated.
pub const MAX_MODAL_DOFS: usize = 3000;

/// The first shift, relative to tr K / tr M (a mean of the pencil's eigenvalues, within a
/// factor ~10 of the largest for beams): far enough above zero that K + σM is positive definite
/// despite rigid-body modes and rounding (whose energy is ~ε·n relative to the entries), and
/// small enough that the lowest modes, which lie between 0 and σ or just above it, still get
/// ~ε·n·σ/ω² relative accuracy in the first pass (1e-12·n for a clamped 1500-element chain).
const FIRST_SHIFT: f64 = 1e-8;

/// Eigenvalues of the first pass below this fraction of its shift are within its rounding
/// (~ε·n·σ, 7e-13·σ at the DOF limit) of zero and are not used as the second shift.
const FIRST_PASS_ZERO: f64 = 1e-8;

fn sub(dense: &[Vec<f64>], rows: &[usize], cols: &[usize]) -> Mat<f64> {
    Mat::from_fn(rows.len(), cols.len(), |i, j| dense[rows[i]][cols[j]])
}

/// The constrained system, reduced and split by mass: dense reduced K and M, the reduced
/// stiffness on its sparse pattern (for the energy check of the modes), the full equation
/// index of each free DOF, and which free DOFs carry mass.
struct Reduced {
    kd: Vec<Vec<f64>>,
    md: Vec<Vec<f64>>,
    pattern: Arc<SparsePattern>,
    kr: Vec<f64>,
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
        let reduced = elimination.shared_pattern();
        let free = elimination.system_dofs().to_vec();
        let nf = free.len();
        if nf > MAX_MODAL_DOFS {
            return Err(CoreError::InvalidAnalysis {
                message: format!(
                    "the model has {nf} free DOFs, more than the {MAX_MODAL_DOFS} a modal analysis takes (it uses dense {nf} × {nf} matrices, {:.1} GB each); use fewer elements (a smaller BeamChain count: the lowest modes of consistent-mass beams converge as h⁴, so a few hundred elements give them to many digits)",
                    (nf * nf * 8) as f64 / 1e9
                ),
            });
        }
        let mut kr = vec![0.0; reduced.nnz()];
        let mut mr = vec![0.0; reduced.nnz()];
        elimination.reduce_matrix_into(k, &mut kr);
        elimination.reduce_matrix_into(m, &mut mr);
        let (kd, md) = (reduced.to_dense(&kr), reduced.to_dense(&mr));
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
        Ok(Self { kd, md, pattern: reduced, kr, free, massive, massless })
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

/// The shifted and inverted problem at shift σ > 0: K_c + σ M_c = R Rᵀ (Cholesky) and
/// A = R⁻¹ M_c R⁻ᵀ, whose eigenvalues are μ = 1 / (ω² + σ). `None` if K_c + σ M_c is not
/// positive definite (K_c has an eigenvalue below −σ).
///
/// Why not M_c = L Lᵀ and C = L⁻¹ K_c L⁻ᵀ: a symmetric eigensolver finds each eigenvalue to
/// ~ε‖C‖ = ε ω²_max, and the transformation itself errs by ~ε‖K‖/λ_min(M). For consistent-mass
/// beams ω²_max is 10⁹–10¹³ times ω²₁ (the rotations' tiny mass), so ω²₁ drowned in that noise:
/// a 90-element cantilever gave 0 Hz or 2 % off, depending on the DOF order (which decides how
/// the rounding of the triangular solves adds up), and an "indefinite" K from 100 elements. With
/// the inverse, the lowest modes are the *largest* μ, and the eigensolver's error ~ε μ_max is
/// relative to them: ω² = 1/μ − σ errs by ~ε·n·(ω² + σ)²/σ, a few ε relative for σ ≈ ω².
fn shift_invert(kc: &Mat<f64>, mc: &Mat<f64>, sigma: f64, vectors: bool) -> Result<Option<Shifted>, CoreError> {
    let n = kc.nrows();
    let ks = Mat::from_fn(n, n, |i, j| kc[(i, j)] + sigma * mc[(i, j)]);
    let Ok(llt) = ks.llt(Side::Lower) else { return Ok(None) };
    let r = llt.L().to_owned();
    drop(ks);
    // A = R⁻¹ M R⁻ᵀ: X = R⁻¹ M, then A = R⁻¹ Xᵀ (M symmetric).
    let mut x = mc.to_owned();
    solve_lower_triangular_in_place(r.as_ref(), x.as_mut(), Par::Seq);
    let mut a = x.transpose().to_owned();
    drop(x);
    solve_lower_triangular_in_place(r.as_ref(), a.as_mut(), Par::Seq);
    let a = Mat::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
    let failed = |e| CoreError::Backend(format!("symmetric eigen-decomposition failed: {e:?}"));
    // Ascending μ is descending ω²: reverse.
    let (mu, z) = if vectors {
        let eig = a.self_adjoint_eigen(Side::Lower).map_err(failed)?;
        let s = eig.S().column_vector();
        let mu: Vec<f64> = (0..n).rev().map(|i| s[i]).collect();
        let u = eig.U();
        (mu, Some(Mat::from_fn(n, n, |i, j| u[(i, n - 1 - j)])))
    } else {
        let mut mu = a.self_adjoint_eigenvalues(Side::Lower).map_err(failed)?;
        mu.reverse();
        (mu, None)
    };
    Ok(Some(Shifted { sigma, mu, z, r }))
}

/// The result of [`shift_invert`]: μ descending (ω² ascending), the eigenvectors z of A in that
/// order (if asked for) and the factor R.
struct Shifted {
    sigma: f64,
    mu: Vec<f64>,
    z: Option<Mat<f64>>,
    r: Mat<f64>,
}

impl Shifted {
    fn omega2(&self, j: usize) -> f64 {
        1.0 / self.mu[j] - self.sigma
    }

    /// The first `count` modes φ_m = R⁻ᵀ z / √μ (M-orthonormal: φᵀ(K + σM)φ = zᵀz/μ = 1/μ and
    /// φᵀMφ = zᵀAz/μ = 1).
    fn modes(&self, count: usize) -> Mat<f64> {
        let z = self.z.as_ref().expect("eigenvectors were computed");
        let mut phi = z.subcols(0, count).to_owned();
        solve_upper_triangular_in_place(self.r.transpose(), phi.as_mut(), Par::Seq);
        for j in 0..count {
            let scale = 1.0 / self.mu[j].sqrt();
            phi.col_mut(j).iter_mut().for_each(|v| *v *= scale);
        }
        phi
    }
}

fn indefinite(detail: String) -> CoreError {
    CoreError::InvalidAnalysis {
        message: format!("the stiffness matrix is indefinite ({detail}); check for negative stiffnesses"),
    }
}

/// The lowest `count` modes of K_c φ = ω² M_c φ, in two passes of [`shift_invert`]: the first at
/// σ₁ = [`FIRST_SHIFT`]·tr K/tr M, eigenvalues only, locates the lowest ω² that is clearly not
/// zero; the second is shifted there (σ₂ ≈ ω²_low, the best accuracy for the modes asked for) and
/// gives the vectors. Rigid-body modes (ω² = 0) need no special case: μ = 1/σ.
fn lowest_modes(kc: &Mat<f64>, mc: &Mat<f64>, count: usize) -> Result<Shifted, CoreError> {
    let n = kc.nrows();
    let (trace_k, trace_m) = (0..n).fold((0.0, 0.0), |(a, b), i| (a + kc[(i, i)], b + mc[(i, i)]));
    let ratio = trace_k / trace_m;
    // No stiffness at all (point masses on nothing): every mode is rigid, any shift does.
    let sigma1 = if ratio.is_finite() && ratio > 0.0 { FIRST_SHIFT * ratio } else { 1.0 };
    let Some(first) = shift_invert(kc, mc, sigma1, false)? else {
        return Err(indefinite(format!(
            "K + σM is not positive definite for σ = {sigma1:.3e} (rad/s)², so K has an eigenvalue ω² below −{sigma1:.3e}"
        )));
    };
    let low = (0..count).map(|j| first.omega2(j)).find(|&w2| w2 > FIRST_PASS_ZERO * sigma1);
    if let Some(sigma2) = low
        && let Some(second) = shift_invert(kc, mc, sigma2, true)?
    {
        return Ok(second);
    }
    // All modes asked for are rigid, or (in theory only) the factor at σ₂ failed: σ₁ is fine.
    shift_invert(kc, mc, sigma1, true)?.ok_or_else(|| indefinite(format!("K + σM failed at σ = {sigma1:.3e}")))
}

/// Computes the lowest `n_modes` modes of K φ = ω² M φ with the DOFs `constrained` held at zero.
///
/// `k` and `m` are value arrays on `pattern` (from one [`crate::Assembler`]). Returns fewer modes
/// if fewer free DOFs carry mass. A mode is reported as rigid (ω² = 0 exactly, 0 Hz) only if its
/// energy passes the static solver's mechanism test: its Jacobi-scaled Rayleigh quotient on the
/// reduced stiffness, computed in compensated arithmetic, is within the rounding noise of that
/// energy (|ρ| ≤ ν, the static mechanism check's rule). A mode between ν and
/// [`crate::ROUNDING_MARGIN`]·ν cannot be told from a rigid one and is refused; one with ρ < −ν
/// shows an indefinite K.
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
    if mc.llt(Side::Lower).is_err() {
        return Err(CoreError::IndefiniteMass { dofs: reduced.dofs_of(map, &reduced.massive) });
    }
    let count = n_modes.min(kc.nrows());
    let shifted = lowest_modes(&kc, &mc, count)?;
    // φ_m for the first `count` modes, φ_s = −K_ss⁻¹ K_sm φ_m.
    let phi_m = shifted.modes(count);
    let phi_s = recover.as_ref().map(|r| r * &phi_m);
    let mut modes = Modes {
        eigenvalues: Vec::with_capacity(count),
        frequencies_hz: Vec::with_capacity(count),
        shapes: Vec::with_capacity(count),
        massless: reduced.massless.iter().map(|&i| reduced.free[i]).collect(),
    };
    for j in 0..count {
        let w2 = reduced.checked_omega2(map, shifted.omega2(j), &phi_m, phi_s.as_ref(), j)?;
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
        let reduced = self.reduced_shape(phi_m, phi_s, j);
        for (r, &i) in self.free.iter().enumerate() {
            shape[i] = reduced[r];
        }
        let peak = shape.iter().copied().fold(0.0_f64, |a, v| if v.abs() > a.abs() { v } else { a });
        if peak < 0.0 {
            shape.iter_mut().for_each(|v| *v = 0.0 - *v); // 0 − v keeps constrained zeros at +0
        }
        shape
    }

    /// Mode `j` on the free DOFs (the reduced system's rows).
    fn reduced_shape(&self, phi_m: &Mat<f64>, phi_s: Option<&Mat<f64>>, j: usize) -> Vec<f64> {
        let mut shape = vec![0.0; self.free.len()];
        for (r, &i) in self.massive.iter().enumerate() {
            shape[i] = phi_m[(r, j)];
        }
        if let Some(ps) = phi_s {
            for (r, &i) in self.massless.iter().enumerate() {
                shape[i] = ps[(r, j)];
            }
        }
        shape
    }

    /// ω² of mode `j` as reported: `omega2` from the eigenvalue, or exactly 0 for a rigid-body
    /// mode, decided by the mode's scaled energy ρ against its rounding noise ν (on the reduced
    /// sparse K, compensated; see [`try_modes`]).
    fn checked_omega2(
        &self,
        map: &DofMap,
        omega2: f64,
        phi_m: &Mat<f64>,
        phi_s: Option<&Mat<f64>>,
        j: usize,
    ) -> Result<f64, CoreError> {
        let mut y = self.reduced_shape(phi_m, phi_s, j);
        let Rayleigh { rho, noise, .. } = rayleigh(&self.pattern, &self.kr, &mut y);
        let moving = || {
            let mut rows: Vec<usize> = (0..y.len()).collect();
            rows.sort_by(|&a, &b| y[b].abs().total_cmp(&y[a].abs()));
            rows.truncate(4);
            self.dofs_of(map, &rows)
        };
        if rho.abs() <= noise {
            return Ok(0.0);
        }
        if rho < 0.0 {
            return Err(indefinite(format!(
                "mode {} has ω² = {omega2:.3e} (rad/s)² < 0 and moves {}",
                j + 1,
                moving().iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
            )));
        }
        if rho <= ROUNDING_MARGIN * noise || omega2.is_nan() || omega2 <= 0.0 {
            return Err(CoreError::InaccurateFactorization {
                condition: 1.0 / rho,
                dofs: moving(),
                precision: Precision::F64,
            });
        }
        Ok(omega2)
    }
}
