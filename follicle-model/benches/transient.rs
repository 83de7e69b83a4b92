//! A 1e5-step transient of the 20-DOF dynamic follicle (`models/luo2021-dynamic.ron`, Newmark
//! average acceleration, Δt = 1 µs to t = 0.1 s), the effective stiffness factored once.
//!
//! `cargo bench -p follicle-model --bench transient`. Issue #4's target: under 0.1 s.

use criterion::{Criterion, criterion_group, criterion_main};
use fem_core::Integrator;
use fem_model::dynamics::{Transient, TransientSettings};

fn bench(c: &mut Criterion) {
    let model = follicle_model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/luo2021-dynamic.ron")).unwrap();
    let values = model.evaluate(&[]).unwrap();
    let settings = TransientSettings { dt: 1e-6, t_end: 0.1, integrator: Integrator::AverageAcceleration };
    let theta = model.dof_map().index(model.constraints()[0].dof).unwrap_or(0);
    let mut group = c.benchmark_group("transient");
    group.sample_size(10);
    group.bench_function("luo2021_dynamic_1e5_steps", |b| {
        b.iter(|| {
            let mut t = Transient::try_new(&model, &values, settings).unwrap();
            let mut acc = 0.0;
            let steps = t.run_with(|_, u, _, _| acc += u[theta]).unwrap();
            assert_eq!(steps, 100_000);
            std::hint::black_box(acc)
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
