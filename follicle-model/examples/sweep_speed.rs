//! Solves per second of the baseline follicle model in a one-thread parameter sweep through the
//! public solver API, with and without the r(x) post-processing.
//!
//! `cargo run --release -p follicle-model --example sweep_speed -- 100000`

use std::time::Instant;

use follicle_model::profile::FollicleResult;
use follicle_model::{BcMethod, Model};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let model = Model::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/luo2021.ron")).unwrap();
    let k3 = model.parameters().index("k3").unwrap();
    for bc in [BcMethod::Penalty, BcMethod::Elimination] {
        let mut solver = model.solver(bc).unwrap();
        let points: Vec<Vec<f64>> =
            (0..n).map(|i| model.evaluate(&[(k3, 1e4 * 100f64.powf(i as f64 / n as f64))]).unwrap()).collect();
        let t = Instant::now();
        let mut acc = 0.0;
        for p in &points {
            acc += solver.solve(p).unwrap().solution.displacements[4];
        }
        let solve = t.elapsed().as_secs_f64();
        let t = Instant::now();
        for p in points.iter().take(n / 10) {
            let s = solver.solve(p).unwrap();
            acc += FollicleResult::try_new(&model, &s).unwrap().r_rs;
        }
        let post = t.elapsed().as_secs_f64() * 10.0;
        println!(
            "{bc:?}: {:.2} µs per solve ({:.0} solves/s), {:.2} µs with r(x) post-processing (checksum {acc:.3e})",
            solve / n as f64 * 1e6,
            n as f64 / solve,
            post / n as f64 * 1e6
        );
    }
}
