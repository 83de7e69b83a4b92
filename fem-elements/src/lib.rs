//! # fem-elements
//!
//! Elements for [`fem_core`]: the planar [`EulerBernoulliBeam`] (Luo et al. 2021, Eq. 2), the
//! [`RigidBeam`] for stiff bodies, the linear [`Spring`] (Eq. 3), and for dynamics the
//! viscous [`Dashpot`] and the [`PointMass`]. The beam carries a consistent or lumped mass matrix.
//! For large rotations, [`CorotationalBeam`] and [`CorotationalBar`] follow a plane
//! [`FrameBeam`] or bar through any rigid motion, with small strains. [`PoleContact`] presses a rigid pole on a chain of them (frictionless,
//! penalty), the contact point sliding along the deformed chain.
//!
//! Units are SI: m, rad, Pa, m⁴, N/m, kg, N·s/m. Elements know nothing about models; they are built from
//! numbers and node identifiers.

mod beam;
mod contact;
mod corotational;
mod dashpot;
mod error;
mod frame;
mod frame_load;
mod point_mass;
mod rigid_beam;
mod spring;
mod tapered_beam;

pub use beam::{
    EulerBernoulliBeam, hermite_deflection, hermite_deflection_with, hermite_mass, hermite_shape, hermite_stiffness,
    hermite_stiffness_extended,
};
pub use contact::{ContactPoint, PENALTY_FACTOR, PoleContact};
pub use corotational::{CorotationalBar, CorotationalBeam};
pub use dashpot::Dashpot;
pub use error::ElementError;
pub use frame::{AxialLink, FrameAxes, FrameBeam, FrameDim, FrameParts, FrameSection, LinkKind};
pub use frame_load::{MemberLoad, SectionForces};
pub use point_mass::PointMass;
pub use rigid_beam::RigidBeam;
pub use spring::{SLACK_TANGENT, Spring, SpringLaw};
pub use tapered_beam::TaperedBeam;

/// Second moment of area of a solid circular section of `radius` (m): I = π R⁴ / 4, in m⁴.
pub fn circular_second_moment(radius: f64) -> f64 {
    std::f64::consts::PI * radius.powi(4) / 4.0
}
