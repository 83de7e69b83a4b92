//! The cost of double-double (issue #14): a clamped cantilever of N = 1e5 Hermite elements, which
//! f64 cannot resolve, against the f64 attempt on the same system, with the N = 1e4 cantilever
//! (solved in f64 with refinement) for scale. Phases: the f64 attempt (assembly, factor, refined
//! check, refusal), the double-double solve alone (assembly in double-double, factor, refinement,
//! check), and the whole solve by need (`solve_elements_into`: both).
//!
//! `cargo bench -p fem-elements --bench fine_cantilever`

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use fem_core::{
    Assembler, ConstraintMethod, Dof, DofKind, DofMap, MatrixKind, NodeId, Precision, StaticSolution, StaticSolver,
};
use fem_elements::EulerBernoulliBeam;

/// A unit cantilever (L = 1 m, EI = 1 N·m²) of `n` elements, its map and assembler.
fn cantilever(n: usize) -> (Vec<EulerBernoulliBeam>, DofMap, Assembler) {
    let h = 1.0 / n as f64;
    let beams: Vec<_> =
        (0..n).map(|i| EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), h, 1.0, 1.0).unwrap()).collect();
    let map = DofMap::from_elements(&beams);
    let asm = Assembler::try_new(&map, &beams).unwrap();
    (beams, map, asm)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("fine_cantilever");
    group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(5));
    for n in [10_000usize, 100_000] {
        let (beams, map, asm) = cantilever(n);
        let clamp = [Dof::new(NodeId(0), DofKind::Uy), Dof::new(NodeId(0), DofKind::Rz)];
        let mut f = vec![0.0; map.len()];
        f[map.index(Dof::new(NodeId(n), DofKind::Uy)).unwrap()] = 1.0;
        let solver =
            || StaticSolver::try_new(&map, asm.pattern().clone(), &clamp, ConstraintMethod::Elimination).unwrap();
        let mut out = StaticSolution::default();
        let mut s = solver();
        group.bench_with_input(BenchmarkId::new("f64_attempt", n), &n, |b, _| {
            b.iter(|| {
                let k = asm.assemble(&beams, MatrixKind::Stiffness).unwrap();
                // Solved at 1e4, refused at 1e5.
                let _ = s.solve_into(&k, &f, &[0.0; 2], &mut out);
            })
        });
        if n < 100_000 {
            continue;
        }
        group.bench_with_input(BenchmarkId::new("double_double", n), &n, |b, _| {
            b.iter(|| {
                let k = asm.assemble_extended(&beams).unwrap();
                s.solve_extended_into(&k, &f, &[0.0; 2], &mut out).unwrap();
            })
        });
        group.bench_with_input(BenchmarkId::new("by_need", n), &n, |b, _| {
            b.iter(|| {
                let k = asm.assemble(&beams, MatrixKind::Stiffness).unwrap();
                let precision = s.solve_elements_into(&asm, &beams, &k, &f, &[0.0; 2], &mut out).unwrap();
                assert_eq!(precision, Precision::DoubleDouble);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
