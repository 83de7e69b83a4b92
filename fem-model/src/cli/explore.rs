//! `explore [MODEL] [--study STUDY.ron] [--port N]`: a local web page with a slider per
//! parameter that re-solves the model as a slider moves.
//!
//! The server listens on 127.0.0.1 only and prints its URL as the first line of stdout. It
//! serves one self-contained page (no network, no CDN: [`PAGE`]) and two JSON endpoints, all SI:
//! - `GET /api/model`: the model's name, its parameters with slider ranges
//!   (`{name, unit, value, min, max, log, free}`; log sliders for stiffnesses and moduli) and
//!   the rules of the chosen study;
//! - `GET /api/solve?NAME=VALUE&...`: one static solve with those overrides (the study's fixed
//!   values first): `nodes` `{name, x, ux, uy}` (m), `elements` `{name, kind, nodes}`,
//!   `parameters`, the plugin's extras (for the follicle `r_rs`, `shape`, `profile`,
//!   `landmarks`), `rules` `[{rule, pass}]` and `feasible`, or `{error}` with the message.
//!
//! Requests are answered one at a time: a solve takes microseconds.

use std::io::Write as _;
use std::path::PathBuf;

use serde_json::{Value, json};

use crate::error::ModelError;
use crate::model::{BcMethod, Model, Solution};
use crate::plugin::{Plugin, StudyExtension};
use crate::study::Study;
use crate::study::run::output_value;

/// The explorer page: HTML, CSS and JavaScript in one file.
pub const PAGE: &str = include_str!("explore.html");

/// Most parameters that get a slider (the page would be unusable beyond).
pub const MAX_SLIDERS: usize = 300;

/// Arguments of `explore`.
#[derive(Debug, Clone, clap::Args)]
pub struct ExploreArgs {
    /// The model file (RON); the plugin's default model when left out (follicle:
    /// models/luo2021.ron), or the study's model with `--study`.
    pub model: Option<PathBuf>,
    /// Show the feasibility rules of this study (RON) as pass/fail; its model is explored,
    /// starting from its fixed values.
    #[arg(long, value_name = "STUDY.ron")]
    pub study: Option<PathBuf>,
    /// Port on 127.0.0.1 (0: any free port).
    #[arg(long, default_value_t = 8787)]
    pub port: u16,
}

/// A model (and optionally a study) being explored.
pub struct Explorer<P: Plugin> {
    model: Model,
    study: Option<Study<P>>,
    /// The study's fixed values (parameter index, SI value).
    fixed: Vec<(usize, f64)>,
}

impl<P: Plugin> Explorer<P> {
    /// Loads what `args` names.
    pub fn load(args: &ExploreArgs) -> Result<Self, ModelError> {
        if let Some(path) = &args.study {
            if args.model.is_some() {
                return Err(ModelError::Invalid {
                    path: path.display().to_string(),
                    location: "command line".into(),
                    message: "a study names its own model; leave MODEL out with --study".into(),
                });
            }
            let study = Study::<P>::from_file(path)?;
            let varied = &study.varied_params;
            let fixed = study
                .points
                .first()
                .map(|p| p.overrides.iter().copied().filter(|(i, _)| !varied.contains(i)).collect())
                .unwrap_or_default();
            return Ok(Self { model: study.model.clone(), study: Some(study), fixed });
        }
        let path = match (&args.model, P::DEFAULT_MODEL) {
            (Some(p), _) => p.clone(),
            (None, Some(p)) => PathBuf::from(p),
            (None, None) => {
                return Err(ModelError::Invalid {
                    path: "<command line>".into(),
                    location: "explore".into(),
                    message: "name a model file: explore MODEL.ron".into(),
                });
            }
        };
        Ok(Self { model: Model::load::<P>(&path, None)?, study: None, fixed: Vec::new() })
    }

    /// The answer to `GET /api/model`.
    pub fn describe(&self) -> Value {
        let params = self.model.parameters();
        let values = self.model.evaluate(&self.fixed).unwrap_or_default();
        let all: Vec<usize> = (0..params.len()).collect();
        let sliders: Vec<Value> = params
            .list()
            .iter()
            .enumerate()
            .take(MAX_SLIDERS)
            .map(|(i, p)| {
                let others: Vec<usize> = all.iter().copied().filter(|&j| j != i).collect();
                let free = !params.dependents(&others)[i];
                let v = values.get(i).copied().unwrap_or(0.0);
                let (min, max, log) = slider_range(v, &p.unit);
                json!({"name": p.name, "unit": p.unit, "value": v, "min": min, "max": max, "log": log,
                       "free": free, "source": p.source})
            })
            .collect();
        // A model that does not solve at its own values still gets its sliders; the rule
        // labels come from the first solve then.
        let rules: Vec<String> = self.rules(None).unwrap_or_default().into_iter().map(|(r, _)| r).collect();
        json!({
            "model": self.model.name, "file": self.model.path(), "parameters": sliders,
            "omitted_parameters": params.len().saturating_sub(MAX_SLIDERS),
            "study": self.study.as_ref().map(|s| s.name.clone()), "rules": rules,
        })
    }

    /// The answer to `GET /api/solve?...`: the solve at the study's fixed values overridden by
    /// `pairs`, or `{error}`.
    pub fn solve(&self, pairs: &[(String, f64)]) -> Value {
        match self.try_solve(pairs) {
            Ok(v) => v,
            Err(e) => json!({"error": e.to_string()}),
        }
    }

    fn try_solve(&self, pairs: &[(String, f64)]) -> Result<Value, ModelError> {
        let mut overrides = self.fixed.clone();
        overrides.extend(self.model.overrides(pairs)?);
        let solution = self.model.solve(&overrides, BcMethod::Penalty)?;
        let extras = P::solve_extras(&self.model, &solution)?;
        let (names, u) = (self.model.node_names(), &solution.solution.displacements);
        let dof = |n: usize, kind| {
            self.model.dof_map().index(fem_core::Dof::new(fem_core::NodeId(n), kind)).map_or(0.0, |i| u[i])
        };
        let nodes: Vec<Value> = (0..names.len())
            .map(|n| {
                let [x, y, _] = crate::vtk::node_position(&solution.instance, n);
                json!({"name": names[n], "x": x, "y": y, "ux": dof(n, fem_core::DofKind::Ux),
                       "uy": dof(n, fem_core::DofKind::Uy)})
            })
            .collect();
        let elements: Vec<Value> = self
            .model
            .elements()
            .iter()
            .map(|e| {
                json!({"name": e.name, "kind": e.kind.kind_name(),
                            "nodes": e.compiled.nodes.iter().map(|n| n.0).collect::<Vec<_>>()})
            })
            .collect();
        let rules: Vec<Value> =
            self.rules(Some(&solution))?.into_iter().map(|(rule, pass)| json!({"rule": rule, "pass": pass})).collect();
        let feasible = rules.iter().all(|r| r["pass"] == json!(true));
        let parameters: serde_json::Map<String, Value> = self
            .model
            .parameters()
            .list()
            .iter()
            .zip(&solution.instance.parameters)
            .map(|(p, v)| (p.name.clone(), json!(v)))
            .collect();
        let mut out = json!({"nodes": nodes, "elements": elements, "rules": rules, "feasible": feasible,
                             "parameters": parameters});
        for (k, v) in extras.json {
            out[k] = v;
        }
        Ok(out)
    }

    /// The study's rules as (readable rule, holds at `solution`); holds is false without one.
    fn rules(&self, solution: Option<&Solution>) -> Result<Vec<(String, bool)>, ModelError> {
        let Some(study) = &self.study else { return Ok(Vec::new()) };
        let Some(solution) = solution else {
            // Labels only: evaluate at the study's first point for the plugin's labels.
            return Ok(self
                .rules(Some(&self.model.solve(&self.fixed, BcMethod::Penalty)?))?
                .into_iter()
                .map(|(r, _)| (r, false))
                .collect());
        };
        let values = &solution.instance.parameters;
        let mut outputs: Vec<f64> =
            study.outputs.iter().map(|o| output_value(&self.model, solution, values, &o.kind)).collect();
        let ext = study.ext();
        let (point, _) = ext.evaluate(&mut ext.worker(), study, values, solution, &mut outputs)?;
        let mut verdicts: Vec<(String, bool)> = study
            .bounds
            .iter()
            .map(|b| {
                let o = &study.outputs[b.output];
                let v = outputs[b.output];
                (format!("{} ≤ {} ≤ {} ({})", fmt(b.min), o.name, fmt(b.max), o.unit), (b.min..=b.max).contains(&v))
            })
            .collect();
        verdicts.extend(ext.rule_verdicts(study, &point));
        Ok(verdicts)
    }
}

fn fmt(v: f64) -> String {
    if v.is_infinite() { if v > 0.0 { "∞".into() } else { "−∞".into() } } else { format!("{v:e}") }
}

/// Slider range (min, max, log) around a value in `unit`: two decades either side on a log
/// scale for stiffnesses and moduli (N/m, Pa, N·m/rad), else 0 to twice the value (−1 to 1 at 0).
pub fn slider_range(value: f64, unit: &str) -> (f64, f64, bool) {
    let stiff = ["N/m", "Pa", "N m/rad", "N*m/rad", "N·m/rad"].iter().any(|u| unit.contains(u));
    if stiff && value > 0.0 {
        (value / 100.0, value * 100.0, true)
    } else if value == 0.0 {
        (-1.0, 1.0, false)
    } else {
        (value.min(0.0) * 2.0, value.max(0.0) * 2.0, false)
    }
}

/// Parses `a=1&b=2.5` into (name, value) pairs (URL-decoding `%XX` and `+`).
pub fn parse_query(query: &str) -> Result<Vec<(String, f64)>, ModelError> {
    query.split('&').filter(|s| !s.is_empty()).map(|pair| super::parse_override(&percent_decode(pair))).collect()
}

fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let hex = |b: u8| (b as char).to_digit(16);
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < bytes.len() => match (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                (Some(h), Some(l)) => {
                    out.push((h * 16 + l) as u8);
                    i += 2;
                }
                _ => out.push(b'%'),
            },
            b => out.push(b),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A running explorer: the bound server and its URL.
pub struct Server<P: Plugin> {
    explorer: Explorer<P>,
    server: tiny_http::Server,
    /// `http://127.0.0.1:PORT/`.
    pub url: String,
}

impl<P: Plugin> Server<P> {
    /// Binds 127.0.0.1:`port` (0: any free port).
    pub fn bind(explorer: Explorer<P>, port: u16) -> Result<Self, ModelError> {
        let server = tiny_http::Server::http(("127.0.0.1", port)).map_err(|e| ModelError::Invalid {
            path: "<command line>".into(),
            location: "option --port".into(),
            message: format!("cannot listen on 127.0.0.1:{port}: {e}; choose another port (0: any free one)"),
        })?;
        let addr = server.server_addr().to_ip().map_or_else(|| format!("127.0.0.1:{port}"), |a| a.to_string());
        Ok(Self { explorer, server, url: format!("http://{addr}/") })
    }

    /// Answers requests until the process ends.
    pub fn serve(&self) {
        for request in self.server.incoming_requests() {
            let (status, kind, body) = self.answer(request.url());
            let header = tiny_http::Header::from_bytes(&b"Content-Type"[..], kind.as_bytes()).expect("ASCII header");
            let response = tiny_http::Response::from_data(body).with_status_code(status).with_header(header);
            // A client that went away is not the server's problem.
            let _ = request.respond(response);
        }
    }

    /// (status, content type, body) for a request path with its query.
    pub fn answer(&self, url: &str) -> (u16, &'static str, Vec<u8>) {
        let (path, query) = url.split_once('?').unwrap_or((url, ""));
        const JSON: &str = "application/json; charset=utf-8";
        match path {
            "/" | "/index.html" => (200, "text/html; charset=utf-8", PAGE.as_bytes().to_vec()),
            "/api/model" => (200, JSON, self.explorer.describe().to_string().into_bytes()),
            "/api/solve" => {
                let body = match parse_query(query) {
                    Ok(pairs) => self.explorer.solve(&pairs),
                    Err(e) => json!({"error": e.to_string()}),
                };
                (200, JSON, body.to_string().into_bytes())
            }
            _ => (404, "text/plain; charset=utf-8", b"not found: the explorer serves / and /api/...".to_vec()),
        }
    }
}

/// Runs `explore`: binds, prints the URL (first line of stdout), serves until interrupted.
pub fn run<P: Plugin>(args: &ExploreArgs) -> Result<(), ModelError> {
    let server = Server::bind(Explorer::<P>::load(args)?, args.port)?;
    super::print(&format!("{}\n", server.url))?;
    let _ = writeln!(
        std::io::stderr(),
        "explore: serving {} on {} (Ctrl-C to stop)",
        server.explorer.model.name,
        server.url
    );
    server.serve();
    Ok(())
}
