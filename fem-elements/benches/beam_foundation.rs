//! Assembly and solve of a beam on an elastic foundation (a spring to ground at every node),
//! N = 1e3, 1e4, 1e5 elements: the whole job, and its phases one by one (pattern, symbolic
//! analysis, numeric factorization and solve on a prepared solver), and the single-solve path
//! `StaticSolver::solve_once` (elements made on demand; general path below 4096 DOFs, so at
//! N = 1e3). The N = 1e6 case, with peak
//! memory, is the example binary
//! `cargo run --release -p fem-elements --example beam_foundation -- 1000000`.

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use fem_core::{
    Assembler, Constraint, ConstraintMethod, Dof, DofKind, DofMap, Element, MatrixKind, NodeId, StaticSolver,
};
use fem_elements::{EulerBernoulliBeam, Spring};

fn model(n: usize) -> Vec<Box<dyn Element>> {
    let h = 1.0 / n as f64;
    let ground = NodeId(n + 1);
    let mut elements: Vec<Box<dyn Element>> = Vec::with_capacity(2 * n + 1);
    for i in 0..n {
        elements.push(Box::new(EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), h, 1.0, 1.0).unwrap()));
    }
    // Foundation stiffness 1e-6 × 12EI/h³ per node: a well-conditioned problem at every N.
    let k = 1e-6 * 12.0 / (h * h * h);
    for i in 0..=n {
        elements.push(Box::new(
            Spring::try_new(Dof::new(NodeId(i), DofKind::Uy), Dof::new(ground, DofKind::Uy), k).unwrap(),
        ));
    }
    elements
}

fn ground(n: usize) -> Dof {
    Dof::new(NodeId(n + 1), DofKind::Uy)
}

/// A unit load at mid-span.
fn load(map: &DofMap, n: usize) -> Vec<f64> {
    let mut f = vec![0.0; map.len()];
    f[map.index(Dof::new(NodeId(n / 2), DofKind::Uy)).unwrap()] = 1.0;
    f
}

fn assemble_and_solve(elements: &[Box<dyn Element>], n: usize) -> f64 {
    let map = DofMap::from_elements(elements);
    let asm = Assembler::try_new(&map, elements).unwrap();
    let k = asm.assemble(elements, MatrixKind::Stiffness).unwrap();
    let mut solver =
        StaticSolver::try_new(&map, asm.pattern().clone(), &[ground(n)], ConstraintMethod::Elimination).unwrap();
    solver.solve(&k, &load(&map, n), &[0.0]).unwrap().displacements[0]
}

/// The single-solve path: elements produced on demand, assembled into the reduced profile.
fn solve_once(n: usize) -> f64 {
    let count = 2 * n + 1;
    let element = |i: usize| -> Box<dyn Element> {
        let h = 1.0 / n as f64;
        if i < n {
            Box::new(EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), h, 1.0, 1.0).unwrap())
        } else {
            let k = 1e-6 * 12.0 / (h * h * h);
            Box::new(Spring::try_new(Dof::new(NodeId(i - n), DofKind::Uy), ground(n), k).unwrap())
        }
    };
    let map = DofMap::from_element_fn(count, element);
    let fixed = [Constraint { dof: ground(n), value: 0.0 }];
    StaticSolver::solve_once(&map, count, element, &fixed, &load(&map, n)).unwrap().0.displacements[0]
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("beam_on_foundation");
    group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(2));
    for n in [1_000usize, 10_000, 100_000] {
        let elements = model(n);
        group.bench_with_input(BenchmarkId::new("assemble_and_solve", n), &n, |b, &n| {
            b.iter(|| assemble_and_solve(&elements, n))
        });
        group.bench_with_input(BenchmarkId::new("solve_once", n), &n, |b, &n| b.iter(|| solve_once(n)));
        let map = DofMap::from_elements(&elements);
        group.bench_with_input(BenchmarkId::new("pattern", n), &n, |b, _| {
            b.iter(|| Assembler::try_new(&map, &elements).unwrap())
        });
        let asm = Assembler::try_new(&map, &elements).unwrap();
        group.bench_with_input(BenchmarkId::new("assemble", n), &n, |b, _| {
            b.iter(|| asm.assemble(&elements, MatrixKind::Stiffness).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("symbolic", n), &n, |b, &n| {
            b.iter(|| {
                StaticSolver::try_new(&map, asm.pattern().clone(), &[ground(n)], ConstraintMethod::Elimination).unwrap()
            })
        });
        let k = asm.assemble(&elements, MatrixKind::Stiffness).unwrap();
        let f = load(&map, n);
        let mut solver =
            StaticSolver::try_new(&map, asm.pattern().clone(), &[ground(n)], ConstraintMethod::Elimination).unwrap();
        let mut out = Default::default();
        group.bench_with_input(BenchmarkId::new("numeric_and_solve", n), &n, |b, _| {
            b.iter(|| solver.solve_into(&k, &f, &[0.0], &mut out).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
