//! Errors of the FEM core.

use crate::dof::Dof;
use crate::element::MatrixKind;
use crate::precision::Precision;

/// Everything that can go wrong in numbering, assembly, constraint handling and solving.
///
/// DOFs are reported as [`Dof`] values; a model layer maps them back to its node names.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum CoreError {
    /// The imposed DOF order names a DOF twice.
    #[error("{dof} appears twice in the imposed DOF order; list each (node, kind) once")]
    DuplicateDof {
        /// The repeated DOF.
        dof: Dof,
    },
    /// An element uses a DOF the imposed order leaves out.
    #[error("{dof} is used by an element but missing from the imposed DOF order; add it")]
    MissingDof {
        /// The missing DOF.
        dof: Dof,
    },
    /// The imposed order names a DOF no element uses (it would have no stiffness).
    #[error("{dof} is in the imposed DOF order but no element uses it; remove it or connect an element to it")]
    UnusedDof {
        /// The unused DOF.
        dof: Dof,
    },
    /// A DOF was looked up that is not numbered.
    #[error("{dof} is not numbered: no element uses it")]
    UnknownDof {
        /// The DOF looked up.
        dof: Dof,
    },
    /// The same DOF carries two constraints.
    #[error("{dof} is constrained twice; keep one constraint per DOF")]
    DuplicateConstraint {
        /// The doubly constrained DOF.
        dof: Dof,
    },
    /// The system has a mechanism: a displacement pattern that costs no energy.
    #[error(
        "the system is singular: a mechanism (zero-energy mode) moves {}; constrain one of these DOFs or connect them to the rest with a stiffness",
        list(dofs)
    )]
    SingularSystem {
        /// The DOFs that take part in the mechanism, largest participation first.
        dofs: Vec<Dof>,
    },
    /// The factorization failed next to stiffnesses that differ by more than f64 resolves (a
    /// spring of 1e35 N/m next to 1e5 N/m, a rigid factor of 1e30, an element of 1e-18 m): the
    /// softer contributions are lost in the rounding of the stiff ones. Not a mechanism: the
    /// model would hold in exact arithmetic.
    #[error(
        "the stiffness matrix is ill-conditioned: the stiffness at {} is more than 1e13 times that of a neighbouring DOF of the same kind (ratio {stiffness_ratio:.1e}), beyond the precision of f64, so the softer stiffnesses there are lost in rounding; this is not a mechanism: bring the extreme stiffnesses (springs, rigid factors, very short elements) closer to their neighbours",
        list(dofs)
    )]
    IllConditioned {
        /// The smallest ratio of diagonal stiffnesses found, soft over stiff, between coupled
        /// DOFs of the same kind (dimensionless, below [`crate::STIFFNESS_RATIO_LIMIT`] =
        /// 1.1e-13): about k/K for a spring k next to a stiffness K.
        stiffness_ratio: f64,
        /// The stiff DOFs (whose diagonal absorbs the soft contributions), the most extreme
        /// first.
        dofs: Vec<Dof>,
    },
    /// The factorization completed but is too inaccurate to solve the system or to tell whether
    /// it has a mechanism: its softest mode has less energy than `precision` can resolve
    /// (iterative refinement does not converge). Typically a mesh far too fine (a chain of N
    /// Hermite beam elements has a scaled condition number of about 2 N⁴: f64 solves up to
    /// N ≈ 10⁴, double-double up to N ≈ 10⁶), or a mechanism hidden by such ill-conditioning.
    #[error(
        "the system is too ill-conditioned for {precision} (scaled condition number at least {condition:.1e}): the factorization cannot resolve the softest mode, which moves {}, so it cannot tell a well-posed system from a mechanism; use fewer elements (a chain of N beam elements has a condition number of about 2·N⁴) or check that these DOFs are supported",
        list(dofs)
    )]
    InaccurateFactorization {
        /// Estimated condition number of the Jacobi-scaled system matrix (a lower bound).
        condition: f64,
        /// The DOFs that move most in the softest mode found, largest first.
        dofs: Vec<Dof>,
        /// The arithmetic that could not resolve it.
        precision: Precision,
    },
    /// A matrix or vector entry is NaN or infinite.
    #[error("non-finite value in {what}; check the element parameters")]
    NonFinite {
        /// Which input held the value.
        what: String,
    },
    /// An element's matrix has a NaN or infinite entry, or adding it overflows the assembled
    /// matrix (|entry| above 1.8e308).
    #[error(
        "the {matrix} matrix of element #{element} (0-based, in assembly order) is not finite or overflows the assembled matrix (NaN or |entry| > 1.8e308); check that element's parameters"
    )]
    NonFiniteElement {
        /// Index of the element in the slice given to the [`crate::Assembler`] (0-based).
        element: usize,
        /// Which matrix.
        matrix: MatrixKind,
    },
    /// A vector passed in has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Length passed.
        got: usize,
        /// Length required.
        expected: usize,
    },
    /// Analysis settings out of range (time step, end time, number of modes, ...).
    #[error("invalid analysis settings: {message}")]
    InvalidAnalysis {
        /// What is wrong and how to fix it.
        message: String,
    },
    /// The mass matrix is negative or not positive definite on the DOFs that carry mass.
    #[error(
        "the mass matrix is not positive definite on {}; check the densities, masses and rotary inertias there (they must be >= 0)",
        list(dofs)
    )]
    IndefiniteMass {
        /// The DOFs concerned.
        dofs: Vec<Dof>,
    },
    /// No free DOF carries mass, so there is nothing to vibrate.
    #[error("no free DOF carries mass; give the beams a density or add point masses")]
    NoMass,
    /// A nonlinear analysis could not reach the end of its load path: an increment failed to
    /// converge even after the step was cut `cuts` times.
    #[error(
        "the nonlinear solve stopped at load factor {load_factor:.6} (the last converged state; path parameter {path:.6} of 1): the increment to path parameter {attempted:.6} did not converge even with the step cut to 2^-{cuts} of its initial size ({reason}); beyond a limit point use displacement control, otherwise allow more steps, iterations or cuts, or looser tolerances"
    )]
    NoConvergence {
        /// The load factor λ of the last converged state (dimensionless; the loads were λ times
        /// the model's).
        load_factor: f64,
        /// The path parameter t of the last converged state (0 to 1).
        path: f64,
        /// The path parameter the failed increment tried to reach.
        attempted: f64,
        /// How many times the step was halved before giving up.
        cuts: usize,
        /// Why the last attempt failed (iteration limit, non-finite state, singular tangent).
        reason: String,
    },
    /// A nonlinear transient analysis could not complete a time step: Newton's iterations did
    /// not converge even with that step halved `cuts` times.
    #[error(
        "the nonlinear transient stopped at t = {time:.6e} s (the last converged step): the step to t = {attempted:.6e} s did not converge even with the time step cut to 2^-{cuts} of dt ({reason}); use a smaller dt, or allow more iterations or cuts, or looser tolerances"
    )]
    TransientNoConvergence {
        /// Time of the last converged step, in s.
        time: f64,
        /// The time the failed (smallest) step tried to reach, in s.
        attempted: f64,
        /// How many times the step was halved before giving up.
        cuts: usize,
        /// Why the last attempt failed (iteration limit, non-finite state, singular tangent).
        reason: String,
    },
    /// The effective stiffness of a time step, M/(β·Δt²) + (1 − α)(γ·C/(β·Δt) + K), overflows
    /// f64 (an entry above 1.8e308) at `dof`; `term` names the part that does.
    #[error(
        "the effective stiffness of a time step dt = {} s overflows f64 at {dof}: its {term} exceeds 1.8e308, the largest f64; {fix}",
        Compact(*dt)
    )]
    EffectiveOverflow {
        /// The DOF of the first entry that overflows.
        dof: Dof,
        /// The term: "mass term M/(β·dt²)", "damping term γ·C/(β·dt)" or "stiffness K".
        term: &'static str,
        /// How to fix it.
        fix: &'static str,
        /// The time step, in s.
        dt: f64,
    },
    /// A failure inside the linear-algebra backend (out of memory, invalid structure).
    #[error("linear-algebra backend failed: {0}")]
    Backend(String),
}

fn list(dofs: &[Dof]) -> String {
    dofs.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
}

/// A value for an error message: as `{}` writes it when that is short (`0.25`, `3500000000`),
/// otherwise with at most 6 significant digits (`0.3`, `1234.57`; in scientific notation below
/// 1e-4 and from 1e12: `1e298`, `1.74533e298`, `1e-320`), so that an absurd input does not print
/// as a 300-digit decimal. The unit is the caller's. Not for result files, which keep every digit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compact(pub f64);

impl std::fmt::Display for Compact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let plain = self.0.to_string();
        // 12 characters hold any value `{}` writes without exponent that a user would type
        // (3.5e9 is "3500000000"); longer, it is either huge, tiny or carries 17 digits.
        if plain.len() <= 12 {
            return f.write_str(&plain);
        }
        let magnitude = self.0.abs();
        if (1e-4..1e12).contains(&magnitude) {
            // Six significant digits without exponent: 0.30000000000000004 reads 0.3.
            let decimals = (5 - magnitude.log10().floor() as i32).max(0) as usize;
            let fixed = format!("{:.decimals$}", self.0);
            let fixed = if fixed.contains('.') { fixed.trim_end_matches('0').trim_end_matches('.') } else { &fixed };
            return f.write_str(fixed);
        }
        // The shortest exact form when it is short (a subnormal 1e-320 is 9.99989e-321 to six
        // digits, but reads back as the 1e-320 the user wrote).
        let shortest = format!("{:e}", self.0);
        if shortest.len() <= 12 {
            return f.write_str(&shortest);
        }
        let sci = format!("{:.5e}", self.0);
        let (mantissa, exponent) = sci.split_once('e').expect("`{:e}` writes an exponent");
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        write!(f, "{mantissa}e{exponent}")
    }
}

#[cfg(test)]
mod tests {
    use super::Compact;

    #[test]
    fn compact_values_are_short_and_keep_six_digits() {
        assert_eq!(Compact(0.25).to_string(), "0.25");
        assert_eq!(Compact(3.5e9).to_string(), "3500000000");
        assert_eq!(Compact(1e298).to_string(), "1e298");
        assert_eq!(Compact(-1e-320).to_string(), "-1e-320");
        // pi/180 · 1e300: six significant digits, rounded.
        assert_eq!(Compact(1.7453292519943294e298).to_string(), "1.74533e298");
        assert_eq!(Compact(0.1 + 0.2).to_string(), "0.3");
        assert_eq!(Compact(1234.56789012345).to_string(), "1234.57");
        assert_eq!(Compact(f64::INFINITY).to_string(), "inf");
        assert_eq!(Compact(f64::NAN).to_string(), "NaN");
    }
}
