//! The `fem study` command at its edges (issue #15): an interrupted run leaves no temporary
//! file, a refused run no empty folder, and `--out` naming a file is refused as such.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

/// A temporary folder for test `tag`.
fn dir(tag: &str) -> common::Dir {
    common::Dir::new("study-limits", tag)
}

/// A study of the shipped cantilever with `design` over its length.
fn study(dir: &Path, design: &str) -> PathBuf {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/examples/cantilever.ron");
    let text = format!(
        r#"Study(schema_version: 1, name: "s", model: "{}", design: {design},
            vary: [Param(name: "length", values: Uniform(from: 0.5, to: 2.0))],
            outputs: [Dof(name: "tip", node: "N10", dof: Uy)])"#,
        model.display()
    );
    let path = dir.join("s.ron");
    std::fs::write(&path, text).unwrap();
    path
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|r| r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect())
        .unwrap_or_default();
    names.sort();
    names
}

#[test]
fn an_interrupted_run_removes_its_temporary_file() {
    let d = dir("interrupt");
    // 5·10⁷ points take minutes: the run is stopped while it writes.
    let s = study(&d.0, "Random(points: 50000000, seed: 1)");
    let out = d.0.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fem"))
        .args(["study", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "1"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let tmp = loop {
        let found = files_in(&out).into_iter().find(|n| n.contains(".tmp-"));
        if let Some(name) = found
            && std::fs::metadata(out.join(&name)).is_ok_and(|m| m.len() > 0)
        {
            break name;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "no temporary results file appeared");
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it was interrupted");
        std::thread::sleep(Duration::from_millis(50));
    };
    // SIGTERM, as a job scheduler's time limit sends it.
    let killed = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "an interrupted run exits with 130");
    assert!(!out.join(&tmp).exists(), "{tmp} is left behind");
    assert!(files_in(&out).iter().all(|n| !n.starts_with("results")), "{:?}", files_in(&out));
}

#[test]
fn a_run_refused_before_it_writes_leaves_no_folder() {
    let d = dir("refused");
    // The cantilever cannot be solved at length 0: the estimate's probe fails.
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/examples/cantilever.ron");
    let text = format!(
        r#"Study(schema_version: 1, name: "s", model: "{}",
            vary: [Param(name: "length", values: List([0.0]))],
            outputs: [Dof(name: "tip", node: "N10", dof: Uy)])"#,
        model.display()
    );
    let s = d.0.join("s.ron");
    std::fs::write(&s, text).unwrap();
    let out = d.0.join("new-folder");
    let run = Command::new(env!("CARGO_BIN_EXE_fem"))
        .args(["study", s.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(!out.exists(), "the refused run left {}", out.display());
}

#[test]
fn out_naming_a_file_is_refused_as_not_a_folder() {
    let d = dir("outfile");
    let s = study(&d.0, "Random(points: 3, seed: 1)");
    let file = d.0.join("a-file");
    std::fs::write(&file, "keep me").unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_fem"))
        .args(["study", s.to_str().unwrap(), "--out", file.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(err.contains("is not a folder") && err.contains("--out"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
}
