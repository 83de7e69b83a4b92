//! The arithmetic a solve ran in: f64, or double-double for systems f64 cannot resolve.
//!
//! A double-double holds a value as the unevaluated sum hi + lo of two f64 (|lo| ≤ ulp(hi)/2):
//! 106 significant bits, about 32 decimal digits, with f64's exponent range. The type is
//! `qd::Quad` (already a dependency of faer, which uses it for its own extended precision),
//! whose products use the fused multiply-add: exact, but without the `fma` target feature a
//! library call, so a double-double operation costs some 10 to 30 f64 operations. It is used
//! only where f64 is too inaccurate (see [`crate::StaticSolver::solve_elements_into`]).

use std::ops::{Add, AddAssign, Mul, Sub, SubAssign};

/// A double-double number, value `.0 + .1` (both f64, |.1| ≤ ulp(.0)/2): ~32 significant digits.
pub type DoubleDouble = qd::Quad;

/// The relative rounding unit of double-double arithmetic taken as its "ε": f64::EPSILON²
/// (4.9e-32, four times the unit roundoff 2⁻¹⁰⁶), the analogue of using ε = 2⁻⁵² for f64.
pub(crate) const EXTENDED_EPSILON: f64 = f64::EPSILON * f64::EPSILON;

/// The arithmetic a system was factored and solved in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// IEEE double precision, ~16 significant digits: every solve starts here.
    F64,
    /// Double-double ([`DoubleDouble`]), ~32 significant digits, element matrices included.
    DoubleDouble,
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Precision::F64 => "f64 (16 digits)",
            Precision::DoubleDouble => "double-double (32 digits)",
        })
    }
}

/// The arithmetic the constraint strategies are written in once, for f64 and double-double
/// alike (for f64 the operations, and so the results, are exactly those of plain f64 code).
pub(crate) trait Scalar:
    Copy + From<f64> + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + AddAssign + SubAssign
{
}

impl<T> Scalar for T where
    T: Copy + From<f64> + Add<Output = T> + Sub<Output = T> + Mul<Output = T> + AddAssign + SubAssign
{
}
