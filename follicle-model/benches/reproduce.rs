//! `follicle reproduce` end to end: load the five study files of Luo et al. 2021 Figs 5–8, run
//! every grid (1 279 solves) in parallel, compute the paper-vs-ours rows, and render and write
//! every figure (SVG and PNG) and table.
//!
//! `cargo bench -p follicle-model --bench reproduce`. Issue #3's target: under 2 s on 2 cores.

use criterion::{Criterion, criterion_group, criterion_main};
use follicle_model::paper::find_models_dir;
use follicle_model::reproduce::reproduce;

fn bench(c: &mut Criterion) {
    let out = std::env::temp_dir().join(format!("follicle-reproduce-bench-{}", std::process::id()));
    let studies = find_models_dir().expect("run from the repository").join("studies");
    let mut group = c.benchmark_group("reproduce");
    group.sample_size(10);
    group.bench_function("all_studies_with_figures", |b| {
        b.iter(|| std::hint::black_box(reproduce(&studies, &out).unwrap().len()))
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&out);
}

criterion_group!(benches, bench);
criterion_main!(benches);
