//! Scale check: a beam of N elements on an elastic foundation (a spring to ground at every node),
//! assembled and solved; prints wall time per phase and peak memory (the maximum resident set
//! so far, read after each phase: where the peak is reached).
//!
//! `cargo run --release -p fem-elements --example beam_foundation -- 1000000 [--general]`
//!
//! By default the single-solve path ([`StaticSolver::solve_once`]) with elements produced on
//! demand; `--general` holds the elements and takes the general path (assembler, full
//! stiffness, elimination, `StaticSolver`), as every solve did before.
//!
//! The default path also measures a memory-traffic peer in the same run, after the solve: a
//! fresh `Vec<f64>` as long as the profile factor of the reduced system, written once and
//! read once. That is the least a solve can do with its factor (assembly writes it, and it
//! must be read back), so `solve_once / peer` is a figure that does not depend on the
//! machine's load or memory speed the way seconds do. Timings on a shared machine are noisy:
//! take the minimum of several runs.

use std::time::Instant;

use fem_core::{
    Assembler, Constraint, ConstraintMethod, Dof, DofKind, DofMap, Element, MatrixKind, NodeId, StaticSolver,
};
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
/// Inlined into each pass that makes the elements (four at N = 1e6, 2e6 elements each): as a
/// call it returned the ~100-byte enum through memory and the caller's wider reads of it
/// stalled on store forwarding (the numbering took 49 ms instead of 32).
#[inline]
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

/// Entries of the profile (skyline) of the reduced system with the DOF `fixed` eliminated:
/// Σ (j − first_j + 1) over the free DOFs j, first_j the lowest free DOF an element couples to
/// j. The length of the factor [`StaticSolver::solve_once`] builds, for the peer.
fn profile_len(map: &DofMap, count: usize, element: impl Fn(usize) -> E, fixed: usize) -> usize {
    let reduced = |i: usize| {
        if i < fixed {
            Some(i)
        } else if i > fixed {
            Some(i - 1)
        } else {
            None
        }
    };
    let mut first: Vec<usize> = (0..map.len() - 1).collect();
    for e in 0..count {
        let free: Vec<usize> = element(e).dofs().iter().filter_map(|&d| reduced(map.index(d).unwrap())).collect();
        let low = free.iter().copied().min().unwrap_or(0);
        free.iter().for_each(|&j| first[j] = first[j].min(low));
    }
    first.iter().enumerate().map(|(j, &f)| j - f + 1).sum()
}

/// The memory-traffic peer: seconds to write a fresh `Vec<f64>` of `len` entries and read it
/// back (summed in eight independent lanes, so that the reads, not the additions, set the
/// pace), and the sum (printed, so that neither pass can be optimised away).
fn memory_peer(len: usize) -> (f64, f64) {
    let t = Instant::now();
    let v: Vec<f64> = (0..len).map(|i| i as f64).collect();
    let lanes = std::hint::black_box(&v).chunks_exact(8).fold([0.0; 8], |mut acc, c| {
        acc.iter_mut().zip(c).for_each(|(a, &x)| *a += x);
        acc
    });
    let sum = lanes.iter().sum::<f64>() + v.chunks_exact(8).remainder().iter().sum::<f64>();
    drop(v);
    (t.elapsed().as_secs_f64(), sum)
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
    let m_solve = peak_rss_mib();
    let len = profile_len(&map, count, |i| element(i, n), map.index(ground.dof).unwrap());
    let (t_peer, peer_sum) = memory_peer(len);
    let solve = (t_solve - t_number).as_secs_f64();
    println!(
        "N = {n}, DOFs = {}: numbering {:.3}s, solve_once ({path:?}) {solve:.3}s, total {:.3}s, peak RSS {m_solve:.0} MiB, \
         u_mid = {:.6e}, ground reaction = {:.6e} N\n  peak RSS after each phase (MiB): numbering {m_number:.0}\n  \
         memory peer (write + read {len} f64, {:.0} MB, sum {peer_sum:.3e}): {t_peer:.3}s; solve_once / peer {:.1}, \
         total / peer {:.1}",
        map.len(),
        t_number.as_secs_f64(),
        t_solve.as_secs_f64(),
        sol.displacements[mid],
        sol.reactions[0],
        len as f64 * 8e-6,
        solve / t_peer,
        t_solve.as_secs_f64() / t_peer,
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
