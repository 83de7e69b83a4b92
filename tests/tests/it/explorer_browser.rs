//! The explorer in a real browser (issue #16 item 4): the test starts `follicle explore`'s
//! server, drives headless Chromium (Debian's `chromium`, installed by .ci/setup-chromium.sh)
//! through the DevTools protocol over `--remote-debugging-pipe` (no WebSocket client needed),
//! moves the k3 slider with the keyboard as a user would, and checks the r(RS) the page shows
//! against the `solve` command's value for the same parameters.
//!
//! Without Chromium on PATH the test is skipped with a note, except under CI (`CI` set), where
//! it fails: CI installs it.

use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use fem_model::cli::explore::{ExploreArgs, Explorer, Server};
use fem_model::{BcMethod, Plugin};
use follicle_model::Follicle;
use integration_tests::model_path;
use serde_json::{Value, json};

fn find_chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n))).find(|p| p.is_file())
}

/// A Chromium driven through the DevTools protocol on file descriptors 3 (commands) and 4
/// (answers and events), JSON messages separated by NUL bytes.
struct Browser {
    child: Child,
    to: ChildStdin,
    from: Receiver<Value>,
    next_id: u64,
    session: Option<String>,
    profile: PathBuf,
}

impl Browser {
    fn launch(exe: &PathBuf, url: &str) -> Self {
        let profile = std::env::temp_dir().join(format!("explorer-chromium-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&profile);
        // The shell maps our pipes to the descriptors --remote-debugging-pipe uses, then execs
        // Chromium (whose Debian launcher execs the browser), so the child is the browser itself.
        let script = "exec \"$0\" \"$@\" 3<&0 4>&1 </dev/null >/dev/null";
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(script)
            .arg(exe)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--remote-debugging-pipe",
                "--window-size=1200,900",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(url)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start chromium");
        let to = child.stdin.take().unwrap();
        let mut reader = BufReader::new(child.stdout.take().unwrap());
        let (tx, from) = channel();
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            while reader.read_until(0, &mut buf).is_ok_and(|n| n > 0) {
                buf.pop_if(|b| *b == 0);
                if let Ok(v) = serde_json::from_slice::<Value>(&buf)
                    && tx.send(v).is_err()
                {
                    break;
                }
                buf.clear();
            }
        });
        Self { child, to, from, next_id: 0, session: None, profile }
    }

    /// Sends a command and waits (at most 20 s) for its answer.
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut msg = json!({"id": id, "method": method, "params": params});
        if let Some(s) = &self.session {
            msg["sessionId"] = json!(s);
        }
        let mut bytes = serde_json::to_vec(&msg).unwrap();
        bytes.push(0);
        self.to.write_all(&bytes).and_then(|()| self.to.flush()).expect("write to chromium");
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let v = self.from.recv_timeout(left).unwrap_or_else(|_| panic!("no answer from chromium to {method}"));
            if v["id"] == json!(id) {
                assert!(v.get("error").is_none(), "{method}: {v}");
                return v["result"].clone();
            }
        }
    }

    /// Evaluates a JavaScript expression in the page and returns its value.
    fn eval(&mut self, expression: &str) -> Value {
        let r = self.call("Runtime.evaluate", json!({"expression": expression, "returnByValue": true}));
        r["result"]["value"].clone()
    }

    /// Polls `expression` until it is true (at most 20 s).
    fn wait_for(&mut self, expression: &str) {
        let deadline = Instant::now() + Duration::from_secs(20);
        while self.eval(expression) != json!(true) {
            assert!(Instant::now() < deadline, "timed out waiting for {expression}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn key(&mut self, key: &str, code: u32) {
        for kind in ["keyDown", "keyUp"] {
            self.call(
                "Input.dispatchKeyEvent",
                json!({"type": kind, "key": key, "code": key, "windowsVirtualKeyCode": code}),
            );
        }
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        self.session = None;
        self.next_id += 1;
        let _ = self.to.write_all(format!("{{\"id\":{},\"method\":\"Browser.close\"}}\0", self.next_id).as_bytes());
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline && matches!(self.child.try_wait(), Ok(None)) {
            std::thread::sleep(Duration::from_millis(50));
        }
        // Our own child, by its handle, if it did not close by itself.
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// r(RS) by the `solve` command's code path (model file, `--set` texts, penalty method).
fn cli_r_rs(set: &[String]) -> f64 {
    let path = model_path("luo2021.ron");
    let (model, solution) =
        fem_model::cli::solve::solve_model::<Follicle>(&path, set, BcMethod::Penalty, None).unwrap();
    let extras = Follicle::solve_extras(&model, &solution).unwrap();
    extras.json["r_rs"].as_f64().unwrap()
}

#[test]
fn moving_the_k3_slider_shows_the_cli_value_of_r_at_the_rs() {
    let Some(exe) = find_chromium() else {
        assert!(std::env::var_os("CI").is_none(), "CI must install chromium (.ci/setup-chromium.sh)");
        eprintln!("explorer_browser: no chromium on PATH; skipped (bash .ci/setup-chromium.sh installs it)");
        return;
    };
    let args = ExploreArgs { model: Some(model_path("luo2021.ron")), study: None, port: 0 };
    let server = Server::bind(Explorer::<Follicle>::load(&args).unwrap(), 0).unwrap();
    let url = server.url.clone();
    assert!(url.starts_with("http://127.0.0.1:"), "{url}");
    // Serves until the test process ends.
    std::thread::spawn(move || server.serve());

    let mut browser = Browser::launch(&exe, &url);
    let deadline = Instant::now() + Duration::from_secs(20);
    let target = loop {
        let targets = browser.call("Target.getTargets", json!({}));
        let page = targets["targetInfos"].as_array().and_then(|t| t.iter().find(|t| t["type"] == "page").cloned());
        if let Some(p) = page {
            break p["targetId"].clone();
        }
        assert!(Instant::now() < deadline, "chromium opened no page");
        std::thread::sleep(Duration::from_millis(100));
    };
    let attached = browser.call("Target.attachToTarget", json!({"targetId": target, "flatten": true}));
    browser.session = Some(attached["sessionId"].as_str().unwrap().to_string());
    browser.wait_for(
        "typeof window.explorer === 'object' && window.explorer.idle() && Number(document.body.dataset.solves) >= 1",
    );

    // The page starts at the model's values: r(RS) as `solve` prints it (2.87 µm).
    let base_shown: f64 = browser.eval("document.getElementById('r_rs').dataset.si").as_str().unwrap().parse().unwrap();
    let base_cli = cli_r_rs(&[]);
    // Same solver and parameters; the page's value went through JSON, which round-trips f64.
    assert_eq!(base_shown, base_cli);

    // Move the k3 slider (log scale, 1e3 to 1e7 N/m over 1000 steps) 150 steps right with the
    // keyboard: k3 = 1e5 · 10^(4 · 150/1000) ≈ 4e5 N/m.
    browser.eval("document.getElementById('s_k3').focus()");
    for _ in 0..150 {
        browser.key("ArrowRight", 39);
    }
    browser.wait_for("window.explorer.idle()");
    let position = browser.eval("Number(document.getElementById('s_k3').value)");
    assert_eq!(position, json!(650), "the slider moved 150 steps from the middle");
    let k3 = browser.eval("document.getElementById('s_k3').dataset.value").as_str().unwrap().to_string();
    let k3_value: f64 = k3.parse().unwrap();
    // 1e5 · 10^0.6 = 3.98e5 N/m, to the rounding of the slider's log map.
    assert!((k3_value / 3.981_071_705_534_973e5 - 1.0).abs() < 1e-12, "k3 = {k3}");
    let shown_si: f64 = browser.eval("document.getElementById('r_rs').dataset.si").as_str().unwrap().parse().unwrap();
    let shown_text = browser.eval("document.getElementById('r_rs').textContent");
    let cli = cli_r_rs(&[format!("k3={k3}")]);
    assert_eq!(shown_si, cli, "page r(RS) vs `follicle solve --set k3={k3}`");
    assert_eq!(shown_text, json!(format!("{:.3}", cli * 1e6)), "the displayed µm value");
    // A stiffer RS spring holds the whisker: r(RS) falls (Fig 8A: 2.86 → 0.32 µm from 1e5 to 1e6).
    assert!(cli < 0.7 * base_cli && cli > 0.0, "r(RS) {cli} m after stiffening k3, {base_cli} m before");
    let shape = browser.eval("document.getElementById('shape').textContent");
    assert!(["C", "S1", "S2"].contains(&shape.as_str().unwrap()), "shape class {shape}");
}

/// The generic explorer's JSON answers without a browser: the cantilever's tip deflection is
/// P L³ / (3 E I) at every slider setting, bad queries are located errors, unknown paths 404.
#[test]
fn the_generic_explorer_answers_with_the_closed_form() {
    use fem_model::NoPlugin;
    let args = ExploreArgs { model: Some(model_path("examples/cantilever.ron")), study: None, port: 0 };
    let server = Server::bind(Explorer::<NoPlugin>::load(&args).unwrap(), 0).unwrap();
    let get = |url: &str| -> (u16, Value) {
        let (status, _, body) = server.answer(url);
        (status, serde_json::from_slice(&body).unwrap_or(Value::Null))
    };
    let (status, model) = get("/api/model");
    assert_eq!(status, 200);
    let params = model["parameters"].as_array().unwrap();
    let e = params.iter().find(|p| p["name"] == "E").unwrap();
    assert_eq!(e["log"], json!(true), "a modulus gets a log slider");
    assert_eq!(e["min"].as_f64().unwrap() * 1e4, e["max"].as_f64().unwrap());
    for (force, length) in [(1.0_f64, 1.0_f64), (2.5, 1.0), (1.0, 0.5)] {
        let (status, res) = get(&format!("/api/solve?tip_force={force}&length={length}"));
        assert_eq!(status, 200, "{res}");
        let p = &res["parameters"];
        let (ei, l, f) = (
            p["E"].as_f64().unwrap() * std::f64::consts::PI * p["radius"].as_f64().unwrap().powi(4) / 4.0,
            length,
            force,
        );
        let tip = res["nodes"].as_array().unwrap().iter().map(|n| n["uy"].as_f64().unwrap().abs()).fold(0.0, f64::max);
        let exact = f * l.powi(3) / (3.0 * ei);
        // Hermite beams are exact for nodal loads; the penalty method leaves ~1e-8 relative.
        assert!((tip - exact).abs() < 1e-6 * exact, "tip {tip} m vs PL³/3EI = {exact} m");
    }
    let (_, bad) = get("/api/solve?no_such=1");
    assert!(bad["error"].as_str().unwrap().contains("no_such"), "{bad}");
    let (_, bad) = get("/api/solve?E=abc");
    assert!(bad["error"].as_str().unwrap().contains("abc"), "{bad}");
    assert_eq!(server.answer("/../etc/passwd").0, 404);
    let (status, kind, page) = server.answer("/");
    assert_eq!((status, kind), (200, "text/html; charset=utf-8"));
    let page = String::from_utf8(page).unwrap();
    // Self-contained: no script, style or image from elsewhere.
    assert!(!page.contains("src=\"http") && !page.contains("href=\"http") && !page.contains("@import"));
}
