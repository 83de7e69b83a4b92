//! Solves per second of the baseline follicle model in a one-thread sweep over k3, through the
//! public solver API: the general solver (`Model::solver`) and the sweep solver
//! (`Model::sweep_solver`, static condensation onto the DOFs k3 connects), with and without the
//! r(x) post-processing. A quick check; `cargo bench -p follicle-model --bench solve` is the
//! measurement.
//!
//! `cargo run --release -p follicle-model --example sweep_speed -- 100000`

use std::time::Instant;

use follicle_model::profile::FollicleResult;
use follicle_model::{BcMethod, Solution};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let model = follicle_model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/luo2021.ron")).unwrap();
    let k3 = model.parameters().index("k3").unwrap();
    let points: Vec<Vec<f64>> =
        (0..n).map(|i| model.evaluate(&[(k3, 1e4 * 100f64.powf(i as f64 / n as f64))]).unwrap()).collect();
    for bc in [BcMethod::Penalty, BcMethod::Elimination] {
        for sweep in [false, true] {
            let mut solver = if sweep { model.sweep_solver(bc, &[k3]) } else { model.solver(bc) }.unwrap();
            let t = Instant::now();
            let mut acc = 0.0;
            let mut out = Solution::default();
            for p in &points {
                solver.solve_into(p, &mut out).unwrap();
                acc += out.solution.displacements[4];
            }
            let solve = t.elapsed().as_secs_f64();
            let t = Instant::now();
            for p in points.iter().take(n / 10) {
                solver.solve_into(p, &mut out).unwrap();
                acc += FollicleResult::try_new(&model, &out).unwrap().r_rs;
            }
            let post = t.elapsed().as_secs_f64() * 10.0;
            println!(
                "{bc:?}, {}: {:.3} µs per solve ({:.0} solves/s), {:.2} µs with FollicleResult (checksum {acc:.6e})",
                if sweep { "sweep solver" } else { "general solver" },
                solve / n as f64 * 1e6,
                n as f64 / solve,
                post / n as f64 * 1e6
            );
        }
    }
}
