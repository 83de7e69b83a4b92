//! # fem-elements
//!
//! Elements for [`fem_core`]: the planar [`EulerBernoulliBeam`] (Luo et al. 2021, Eq. 2), the
//! [`RigidBeam`] used for the follicle wall, and the linear [`Spring`] (Eq. 3).
//!
//! Units are SI: m, rad, Pa, m⁴, N/m. Elements know nothing about models; they are built from
//! numbers and node identifiers.

mod beam;
mod error;
mod rigid_beam;
mod spring;

pub use beam::{EulerBernoulliBeam, hermite_deflection, hermite_shape, hermite_stiffness};
pub use error::ElementError;
pub use rigid_beam::RigidBeam;
pub use spring::Spring;

/// Second moment of area of a solid circular section of `radius` (m): I = π R⁴ / 4, in m⁴.
pub fn circular_second_moment(radius: f64) -> f64 {
    std::f64::consts::PI * radius.powi(4) / 4.0
}
