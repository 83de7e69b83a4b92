//! Element tests, one module per topic, linked into a single test binary.

mod analytic;
mod condensation;
mod conditioning;
mod dynamics;
mod fine_meshes;
mod large_deflection;
mod nonlinear_dynamics;
mod properties;
mod solve_once;
