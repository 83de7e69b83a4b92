//! Issue #6 (a) and (b):
//! - `solve_*`: one baseline follicle solve — build the elements from the parameters, assemble,
//!   impose the constraints, factor, check for a mechanism, solve, recover the reactions;
//! - `sweep_1e5_solves_*`: 1e5 values of k3 on one core through `Model::sweep_solver` (what
//!   `follicle study` uses: static condensation onto the DOFs k3 connects, only the changed
//!   elements rebuilt, no allocation per point), and through the general `Model::solver`
//!   (pattern and symbolic factorization reused, everything numeric redone) for comparison;
//! - `study_1e5_points_{1,2}_threads`: a 1e5-point (k2, k3) study through `Study::run_range`,
//!   the code path of `follicle study` (parameter evaluation, solve, r(RS), shape class and the
//!   feasibility rules per point), on one and on two threads.
//!
//! Throughput is reported per point: criterion prints "elem/s", i.e. solves per second.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use follicle_model::Study;
use follicle_model::{BcMethod, Solution};

const STUDY: &str = r#"Study(
    schema_version: 1,
    name: "bench",
    model: "luo2021.ron",
    vary: [
        Param(name: "k2", values: Log(from: 1e3, to: 1e6, points: 250)),
        Param(name: "k3", values: Log(from: 1e3, to: 1e6, points: 400)),
    ],
    outputs: [R(name: "r_rs", at: Param("x_rs")), Shape],
    feasible: [
        MaxAbsR(at: Param("x_rs"), below: 4.8e-6),
        OneSign(from: Fraction(0.55), to: Fraction(0.65), side: OppositeToDeflection),
    ],
)"#;

fn bench(c: &mut Criterion) {
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
    let model = follicle_model::load(format!("{models}/luo2021.ron")).unwrap();
    let base = model.evaluate(&[]).unwrap();
    let mut group = c.benchmark_group("luo2021");
    for bc in [BcMethod::Penalty, BcMethod::Elimination] {
        let mut solver = model.solver(bc).unwrap();
        let mut out = Solution::default();
        group.bench_function(format!("solve_{bc:?}"), |b| {
            b.iter(|| {
                solver.solve_into(&base, &mut out).unwrap();
                out.solution.displacements[4]
            })
        });
    }
    let k3 = model.parameters().index("k3").unwrap();
    let n = 100_000;
    let points: Vec<Vec<f64>> =
        (0..n).map(|i| model.evaluate(&[(k3, 1e4 * 100f64.powf(i as f64 / n as f64))]).unwrap()).collect();
    group.throughput(Throughput::Elements(n as u64));
    group.sample_size(10);
    for (bc, sweep) in [(BcMethod::Penalty, true), (BcMethod::Elimination, true), (BcMethod::Penalty, false)] {
        let name = format!("sweep_1e5_solves_{bc:?}_{}", if sweep { "sweep_solver" } else { "general_solver" });
        group.bench_function(name, |b| {
            b.iter_batched(
                || (if sweep { model.sweep_solver(bc, &[k3]) } else { model.solver(bc) }.unwrap(), Solution::default()),
                |(mut solver, mut out)| {
                    points
                        .iter()
                        .map(|p| {
                            solver.solve_into(p, &mut out).unwrap();
                            out.solution.displacements[4]
                        })
                        .sum::<f64>()
                },
                BatchSize::LargeInput,
            )
        });
    }
    let study = Study::from_ron(STUDY, std::path::Path::new(&format!("{models}/bench.ron"))).unwrap();
    assert_eq!(study.points.len(), n);
    for threads in [1, 2] {
        group.bench_function(format!("study_1e5_points_{threads}_threads"), |b| {
            b.iter(|| study.run_range(0..n, Some(threads), false).unwrap().points.len())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
