//! Issue #15, item 2: study throughput at scale, measured end to end through the `follicle`
//! binary (start-up, estimate, solving, post-processing and writing results.csv), against a
//! one-core batched NumPy solve of the same points measured in the same run.
//!
//! ```sh
//! cargo bench -p follicle-model --bench scale                  # 1e6 fine Fig 6, shard, 1e8
//! cargo bench -p follicle-model --bench scale -- --big 1e7     # a smaller big case
//! cargo bench -p follicle-model --bench scale -- --big 0 --repeat 1 --no-numpy
//! ```
//!
//! Cases: the 1e6-point `models/studies/fig6-fine.ron` (r at the RS, shape class, both rules)
//! on 1 and 2 threads, and two one-thread runs of it at once (the peer for the two-thread
//! speed-up: what the machine's second core gives independent work); its shard 1/10; a `--big`-point study of the same outputs (k2 × k3 on a
//! √N × √N log grid; default 1e8, about 7 GB of CSV in a temporary folder, deleted after each
//! run); and, in-process on one thread, the solve alone versus the whole point (solve and
//! post-processing and formatting), to split the cost per point. Peak memory is each child's
//! maximum resident set (wait4). Needs `numpy` for the peer (`bash bench/setup.sh`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use follicle_model::{BcMethod, Solution, Study};

const BIN: &str = env!("CARGO_BIN_EXE_follicle");
const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// The length of two files after checking that they hold the same bytes, read in pieces: a
/// child's peak memory starts from this process's resident set when it is spawned (Linux keeps
/// the larger across fork and exec), so the bench never holds a results file whole.
fn same_bytes(a: &Path, b: &Path) -> u64 {
    use std::io::Read;
    let open = |p: &Path| std::io::BufReader::with_capacity(1 << 20, std::fs::File::open(p).expect("results.csv"));
    let (mut fa, mut fb) = (open(a), open(b));
    let (mut ba, mut bb) = (vec![0u8; 1 << 16], vec![0u8; 1 << 16]);
    let mut total = 0u64;
    loop {
        let n = fa.read(&mut ba).expect("read");
        if n == 0 {
            assert_eq!(fb.read(&mut bb).expect("read"), 0, "results.csv differs between 1 and 2 threads");
            return total;
        }
        fb.read_exact(&mut bb[..n]).expect("results.csv differs between 1 and 2 threads");
        assert!(ba[..n] == bb[..n], "results.csv differs between 1 and 2 threads");
        total += n as u64;
    }
}

/// Wall time (s) and peak resident memory (bytes) of one child run.
// The child is reaped by wait4 (which also reports its peak memory), not by `Child::wait`.
#[allow(clippy::zombie_processes)]
fn run(args: &[&str]) -> (f64, u64) {
    let start = Instant::now();
    let child = Command::new(BIN).args(args).stdout(std::process::Stdio::null()).spawn().expect("follicle runs");
    let mut status = 0;
    let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: waits for our own child; `usage` is a valid rusage buffer filled by wait4.
    let (pid, usage) = unsafe {
        let pid = libc::wait4(child.id() as libc::pid_t, &mut status, 0, usage.as_mut_ptr());
        (pid, usage.assume_init())
    };
    let seconds = start.elapsed().as_secs_f64();
    assert!(pid > 0 && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "follicle {args:?} failed");
    (seconds, usage.ru_maxrss as u64 * 1024)
}

/// Wall time (s) of two child runs started together: what the machine's two cores give two
/// independent one-thread jobs, the bound on what two threads of one job can give. (On a shared
/// VM the second core can be far from a whole core; this measures it in the same run.)
#[allow(clippy::zombie_processes)]
fn run_pair(a: &[&str], b: &[&str]) -> f64 {
    let start = Instant::now();
    let spawn = |args: &[&str]| {
        Command::new(BIN).args(args).stdout(std::process::Stdio::null()).spawn().expect("follicle runs")
    };
    let mut children = [spawn(a), spawn(b)];
    for child in &mut children {
        assert!(child.wait().expect("follicle runs").success(), "follicle {a:?} / {b:?} failed");
    }
    start.elapsed().as_secs_f64()
}

fn best_of(repeat: usize, args: &[&str]) -> (f64, u64) {
    (0..repeat).map(|_| run(args)).fold((f64::INFINITY, 0), |(t, m), (t2, m2)| (t.min(t2), m.max(m2)))
}

fn numpy_peer(side: usize, repeat: usize) -> Option<f64> {
    let out = Command::new("python3")
        .args([&format!("{ROOT}/bench/numpy_peer.py"), "--side", &side.to_string(), "--repeat", &repeat.to_string()])
        .output()
        .ok()?;
    if !out.status.success() {
        eprintln!("numpy peer failed: {}", String::from_utf8_lossy(&out.stderr).trim());
        return None;
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).ok()?;
    v["seconds"].as_f64()
}

/// A study file of the fine Fig 6 outputs on a `side` × `side` (k2, k3) grid.
fn big_study(dir: &Path, side: usize) -> PathBuf {
    let path = dir.join("big.ron");
    let text = std::fs::read_to_string(format!("{ROOT}/models/studies/fig6-fine.ron"))
        .expect("fig6-fine.ron")
        .replace("points: 1000", &format!("points: {side}"))
        .replace("\"../luo2021.ron\"", &format!("\"{ROOT}/models/luo2021.ron\""))
        .replace("vary: [", &format!("max_points: {},\n    vary: [", side * side));
    std::fs::write(&path, text).expect("temporary study");
    path
}

struct Row {
    case: String,
    points: usize,
    threads: usize,
    seconds: f64,
    peak: u64,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1));
    let big = value("--big").map_or(1e8, |v| v.parse::<f64>().expect("--big N")) as usize;
    let repeat = value("--repeat").map_or(3, |v| v.parse().expect("--repeat N"));
    let numpy = !args.iter().any(|a| a == "--no-numpy");
    let tmp = std::env::temp_dir().join(format!("follicle-scale-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).expect("temporary folder");
    let fine = format!("{ROOT}/models/studies/fig6-fine.ron");
    let out = |name: &str| tmp.join(name).display().to_string();
    let mut rows = Vec::new();

    // 1. The fine Fig 6, 1e6 points, on 1 and 2 threads (the same bytes), the machine's own
    // two-core scaling (two independent one-thread runs at once) and the NumPy peer, in rounds:
    // each round runs each once, and each takes its best round. The host's speed drifts over
    // minutes (the same run moves by 1.5x); measured side by side, the ratios see the same host.
    let one = |dir: &str| ["study".to_string(), fine.clone(), "--out".into(), out(dir), "--threads".into(), "1".into()];
    let (a, b) = (one("pair-a"), one("pair-b"));
    let (a, b): (Vec<&str>, Vec<&str>) =
        (a.iter().map(String::as_str).collect(), b.iter().map(String::as_str).collect());
    let mut fine_best = [(f64::INFINITY, 0u64); 2];
    let (mut pair, mut peer) = (f64::INFINITY, numpy.then_some(f64::INFINITY));
    for _ in 0..repeat {
        for (threads, best) in [1usize, 2].into_iter().zip(&mut fine_best) {
            let dir = out(&format!("fine{threads}"));
            let (t, m) = run(&["study", &fine, "--out", &dir, "--threads", &threads.to_string()]);
            *best = (best.0.min(t), best.1.max(m));
        }
        pair = pair.min(run_pair(&a, &b));
        // A failed peer is reported once and left out.
        peer = peer.and_then(|p| numpy_peer(1000, 1).map(|t| p.min(t)));
    }
    for (threads, (seconds, peak)) in [1usize, 2].into_iter().zip(fine_best) {
        rows.push(Row { case: "fig6-fine".into(), points: 1_000_000, threads, seconds, peak });
    }
    let _ = (std::fs::remove_dir_all(out("pair-a")), std::fs::remove_dir_all(out("pair-b")));
    let results = |threads: usize| Path::new(&out(&format!("fine{threads}"))).join("results.csv");
    let fine_bytes = same_bytes(&results(1), &results(2));
    for threads in [1usize, 2] {
        let _ = std::fs::remove_dir_all(out(&format!("fine{threads}")));
    }
    // 2. A shard costs its slice.
    let (seconds, peak) =
        best_of(repeat, &["study", &fine, "--shard", "1/10", "--out", &out("shard"), "--threads", "2"]);
    rows.push(Row { case: "fig6-fine --shard 1/10".into(), points: 100_000, threads: 2, seconds, peak });
    // 3. The big study, once per thread count (the CSV is deleted after each run).
    if big > 0 {
        let side = (big as f64).sqrt().round() as usize;
        let study = big_study(&tmp, side);
        for threads in [1usize, 2] {
            let dir = out("big");
            let (seconds, peak) =
                run(&["study", &study.display().to_string(), "--out", &dir, "--threads", &threads.to_string()]);
            let _ = std::fs::remove_dir_all(&dir);
            rows.push(Row { case: format!("{side}x{side} grid"), points: side * side, threads, seconds, peak });
        }
    }
    let split = solve_versus_point(&fine);
    let _ = std::fs::remove_dir_all(&tmp);

    println!(
        "\nstudy throughput, end to end through `follicle study` (best of {repeat}, the 1e6 cases and NumPy in \
         interleaved rounds; big case once)"
    );
    println!(
        "{:<26} {:>11} {:>7} {:>9} {:>16} {:>10}",
        "case", "points", "threads", "wall s", "points/s/core", "peak MB"
    );
    for r in &rows {
        let rate = r.points as f64 / r.seconds / r.threads as f64;
        println!(
            "{:<26} {:>11} {:>7} {:>9.3} {:>16.3e} {:>10.1}",
            r.case,
            r.points,
            r.threads,
            r.seconds,
            rate,
            r.peak as f64 / 1e6
        );
    }
    println!("fig6-fine results.csv: {:.1} MB, identical on 1 and 2 threads", fine_bytes as f64 / 1e6);
    let speedup = |case: &str| {
        let t: Vec<f64> = rows.iter().filter(|r| r.case == case).map(|r| r.seconds).collect();
        (t.len() == 2).then(|| t[0] / t[1])
    };
    let alone = rows.iter().find(|r| r.case == "fig6-fine" && r.threads == 1).expect("measured").seconds;
    println!(
        "the machine: two one-thread fig6-fine runs at once take {pair:.3} s, {:.2}x the throughput of one alone \
         (the most two threads can give on it now)",
        2.0 * alone / pair
    );
    for case in rows.iter().map(|r| r.case.clone()).collect::<std::collections::BTreeSet<_>>() {
        if let Some(s) = speedup(&case) {
            println!("{case}: 2 threads {s:.2}x one");
        }
    }
    if let Some(p) = peer {
        let two = rows.iter().find(|r| r.case == "fig6-fine" && r.threads == 2).expect("measured").seconds;
        println!(
            "NumPy batched solve of the same 1e6 points, one core: {p:.3} s; fig6-fine on 2 threads is {:.1}x faster",
            p / two
        );
    }
    let (solve, point) = split;
    println!(
        "one thread, in process: solve {:.3} µs/point, whole point (solve, r, shape, rules, CSV row) {:.3} µs/point, post-processing {:.3} µs/point",
        solve * 1e6,
        point * 1e6,
        (point - solve) * 1e6
    );
}

/// Seconds per point on one thread for the sweep solve alone, and for the whole streamed point.
fn solve_versus_point(study_path: &str) -> (f64, f64) {
    let study = Study::from_file(study_path).expect("fig6-fine loads");
    let n = 200_000;
    let model = &study.model;
    let mut solver = model.sweep_solver(BcMethod::Penalty, &study.varied_params).expect("solver");
    let mut values = Vec::new();
    let mut solution = Solution::default();
    let overrides: Vec<_> = study.points.iter().take(n).map(|p| p.overrides).collect();
    let start = Instant::now();
    let mut sum = 0.0;
    for o in &overrides {
        model.evaluate_into(o, &mut values).expect("values");
        solver.solve_into(&values, &mut solution).expect("solve");
        sum += solution.solution.displacements[4];
    }
    let solve = start.elapsed().as_secs_f64() / n as f64;
    assert!(sum.is_finite());
    let start = Instant::now();
    study.run_streaming(0..n, Some(1), false, false, &mut std::io::sink(), Path::new("sink")).expect("study runs");
    (solve, start.elapsed().as_secs_f64() / n as f64)
}
