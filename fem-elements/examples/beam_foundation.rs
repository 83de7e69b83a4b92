//! Scale check: a beam of N elements on an elastic foundation (a spring to ground at every node),
//! assembled and solved; prints wall time per phase and peak memory (the maximum resident set
//! so far, read after each phase: where the peak is reached).
//!
//! `cargo run --release -p fem-elements --example beam_foundation -- 1000000`

use std::time::Instant;

use fem_core::{Assembler, ConstraintMethod, Dof, DofKind, DofMap, MatrixKind, NodeId, StaticSolver};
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

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let t0 = Instant::now();
    let ground = NodeId(n + 1);
    let mut elements = Vec::with_capacity(2 * n + 1);
    for i in 0..n {
        elements.push(E::B(EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), 1.0 / n as f64, 1.0, 1.0).unwrap()));
    }
    // Foundation springs of 1e-6 × 12EI/h³: a characteristic length (4EI/(k/h))^¼ of about 25
    // elements, so the system is well conditioned at every N (softer springs on a finer mesh make
    // the foundation vanish below rounding of the beam stiffness).
    let h = 1.0 / n as f64;
    let k_spring = 1e-6 * 12.0 / (h * h * h);
    for i in 0..=n {
        elements.push(E::S(
            Spring::try_new(Dof::new(NodeId(i), DofKind::Uy), Dof::new(ground, DofKind::Uy), k_spring).unwrap(),
        ));
    }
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
