//! (a) One baseline follicle solve — evaluate parameters, build the elements, assemble, impose the
//! constraints, factor, check, solve — and (b) a one-thread sweep of 1e5 parameter points through
//! `ModelSolver`, the code path `follicle study` uses (pattern and symbolic work reused).

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use follicle_model::{BcMethod, Model};

fn bench(c: &mut Criterion) {
    let model = Model::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/luo2021.ron")).unwrap();
    let base = model.evaluate(&[]).unwrap();
    let mut group = c.benchmark_group("luo2021");
    for bc in [BcMethod::Penalty, BcMethod::Elimination] {
        let mut solver = model.solver(bc).unwrap();
        group.bench_function(format!("solve_{bc:?}"), |b| {
            b.iter(|| solver.solve(&base).unwrap().solution.displacements[4])
        });
    }
    let k3 = model.parameters().index("k3").unwrap();
    let n = 100_000;
    let points: Vec<Vec<f64>> =
        (0..n).map(|i| model.evaluate(&[(k3, 1e4 * 100f64.powf(i as f64 / n as f64))]).unwrap()).collect();
    group.throughput(Throughput::Elements(n as u64));
    group.sample_size(10);
    group.bench_function("sweep_1e5_points", |b| {
        b.iter_batched(
            || model.solver(BcMethod::Penalty).unwrap(),
            |mut solver| points.iter().map(|p| solver.solve(p).unwrap().solution.displacements[4]).sum::<f64>(),
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
