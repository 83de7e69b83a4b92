//! Scale check: a beam of N elements on an elastic foundation (a spring to ground at every node),
//! assembled and solved; prints wall time per phase and peak memory (the maximum resident set
//! so far, read after each phase: where the peak is reached).
//!
//! `cargo run --release -p fem-elements --example beam_foundation -- 1000000 [--general]`
//!
//! By default the single-solve path ([`StaticSolver::solve_once`]) with elements produced on
//! demand; `--general` holds the elements and takes the general path (assembler, full
//! stiffness, elimination, `StaticSolver`), as every solve did before.

use std::time::Instant;

use fem_core::{Assembler, Constraint, ConstraintMethod, Dof, DofKind, DofMap, MatrixKind, NodeId, StaticSolver};
use fem_elements::{EulerBernoulliBeam, Spring};

#[derive(Debug, Clone)]
enum E {
    B(EulerBernoulliBeam),
    S(Spring),
}
impl fem_core::Element for E {
    fn dofs(&self) -> &[Dof] {
        match self {
            E::B(b) => b.dofs(),
            E::S(s) => s.dofs(),
        }
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        match self {
            E::B(b) => b.stiffness_into(k),
            E::S(s) => s.stiffness_into(k),
        }
    }
}

fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// Element `i` of the model of `n` beam elements: the beams first, then the foundation springs.
fn element(i: usize, n: usize) -> E {
    let h = 1.0 / n as f64;
    if i < n {
        return E::B(EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), h, 1.0, 1.0).unwrap());
    }
    // Foundation springs of 1e-6 × 12EI/h³: a characteristic length (4EI/(k/h))^¼ of about 25
    // elements, so the system is well conditioned at every N (softer springs on a finer mesh make
    // the foundation vanish below rounding of the beam stiffness).
    let k_spring = 1e-6 * 12.0 / (h * h * h);
    E::S(Spring::try_new(Dof::new(NodeId(i - n), DofKind::Uy), Dof::new(NodeId(n + 1), DofKind::Uy), k_spring).unwrap())
}

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    if std::env::args().any(|a| a == "--general") {
        general(n);
        return;
    }
    let t0 = Instant::now();
    let count = 2 * n + 1;
    let map = DofMap::from_element_fn(count, |i| element(i, n));
    let t_number = t0.elapsed();
    let m_number = peak_rss_mib();
    let mid = map.index(Dof::new(NodeId(n / 2), DofKind::Uy)).unwrap();
    let mut f = vec![0.0; map.len()];
    f[mid] = 1.0;
    let ground = Constraint { dof: Dof::new(NodeId(n + 1), DofKind::Uy), value: 0.0 };
    let (sol, path) = StaticSolver::solve_once(&map, count, |i| element(i, n), &[ground], &f).unwrap();
    let t_solve = t0.elapsed();
    println!(
        "N = {n}, DOFs = {}: numbering {:.3}s, solve_once ({path:?}) {:.3}s, total {:.3}s, peak RSS {:.0} MiB, \
         u_mid = {:.6e}, ground reaction = {:.6e} N\n  peak RSS after each phase (MiB): numbering {m_number:.0}",
        map.len(),
        t_number.as_secs_f64(),
        (t_solve - t_number).as_secs_f64(),
        t_solve.as_secs_f64(),
        peak_rss_mib(),
        sol.displacements[mid],
        sol.reactions[0],
    );
}

/// The general path, phase by phase, with the elements held in memory.
fn general(n: usize) {
    let t0 = Instant::now();
    let ground = NodeId(n + 1);
    let elements: Vec<E> = (0..2 * n + 1).map(|i| element(i, n)).collect();
    let map = DofMap::from_elements(&elements);
    let t_build = t0.elapsed();
    let m_build = peak_rss_mib();
    let asm = Assembler::try_new(&map, &elements).unwrap();
    let t_pattern = t0.elapsed();
    let m_pattern = peak_rss_mib();
    let k = asm.assemble(&elements, MatrixKind::Stiffness).unwrap();
    // A single solve needs neither the elements nor the scatter map any more: the assembled
    // values carry everything. The solver takes the last handle on the full pattern, which
    // elimination needs only while it builds the reduced one.
    drop(elements);
    let pattern = asm.pattern().clone();
    drop(asm);
    let t_assemble = t0.elapsed();
    let m_assemble = peak_rss_mib();
    let mut solver =
        StaticSolver::try_new(&map, pattern, &[Dof::new(ground, DofKind::Uy)], ConstraintMethod::Elimination).unwrap();
    let t_symbolic = t0.elapsed();
    let m_symbolic = peak_rss_mib();
    let mut f = vec![0.0; map.len()];
    f[map.index(Dof::new(NodeId(n / 2), DofKind::Uy)).unwrap()] = 1.0;
    let sol = solver.solve(&k, &f, &[0.0]).unwrap();
    let t_solve = t0.elapsed();
    println!(
        "N = {n}, DOFs = {}: elements {:.3}s, pattern {:.3}s, assemble {:.3}s, symbolic {:.3}s, numeric+solve {:.3}s, total {:.3}s, peak RSS {:.0} MiB, u_mid = {:.6e}\n  peak RSS after each phase (MiB): elements {m_build:.0}, pattern {m_pattern:.0}, assemble {m_assemble:.0}, symbolic {m_symbolic:.0}",
        map.len(),
        t_build.as_secs_f64(),
        (t_pattern - t_build).as_secs_f64(),
        (t_assemble - t_pattern).as_secs_f64(),
        (t_symbolic - t_assemble).as_secs_f64(),
        (t_solve - t_symbolic).as_secs_f64(),
        t_solve.as_secs_f64(),
        peak_rss_mib(),
        sol.displacements[map.index(Dof::new(NodeId(n / 2), DofKind::Uy)).unwrap()]
    );
}
