//! The feasible region of a study with rules, summarised per variable: `feasible.csv` (how
//! many points hold every rule; the range and quantiles of each variable over them) and
//! `feasible_marginals.csv` (the fraction of feasible points in each of [`BINS`] bins of each
//! variable: the chance a point is feasible given that variable's value).
//!
//! Accumulated in two passes over the points (ranges, then histograms of [`FINE_BINS`] bins):
//! while a study streams ([`Region`]), or read back from a `results.csv` ([`write()`]), so that
//! it costs no memory per point and works for any size. Bins and
//! quantiles are in log10 for a variable whose values are all positive and span more than a
//! decade, else linear; quantiles are resolved to 1/[`FINE_BINS`] of the range.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

use super::columnar::Format;
use crate::error::ModelError;
use crate::output::{csv_text, write_atomic};
use crate::study::memo::BitsMemo;

/// Marginal bins per variable in `feasible_marginals.csv`.
pub const BINS: usize = 10;

/// Bins per variable for the quantiles.
pub const FINE_BINS: usize = 4096;

/// Per-variable accumulators.
#[derive(Debug, Clone)]
struct Axis {
    name: String,
    min: f64,
    max: f64,
    feasible_min: f64,
    feasible_max: f64,
    log: bool,
    /// The range's ends on the binning scale (set by [`Region::fix_scales`]).
    lo: f64,
    hi: f64,
    all: Vec<u64>,
    feasible: Vec<u64>,
    /// The fine bins of values counted: a grid's axes repeat their values, and a log axis
    /// would take a logarithm for each.
    bins: BitsMemo<u32>,
}

impl Axis {
    /// [`Axis::bin`] in [`FINE_BINS`], remembered per value.
    fn fine_bin(&mut self, x: f64) -> usize {
        match self.bins.find(x) {
            Ok(k) => k as usize,
            Err(slot) => {
                let k = self.bin(x, FINE_BINS);
                self.bins.keep(slot, x, k as u32);
                k
            }
        }
    }
    fn scaled(&self, x: f64) -> f64 {
        if self.log { x.log10() } else { x }
    }
    fn unscaled(&self, y: f64) -> f64 {
        if self.log { 10f64.powf(y) } else { y }
    }
    fn bin(&self, x: f64, n: usize) -> usize {
        let (lo, hi) = (self.lo, self.hi);
        if hi <= lo {
            return 0;
        }
        (((self.scaled(x) - lo) / (hi - lo) * n as f64) as usize).min(n - 1)
    }
    fn edge(&self, k: usize, n: usize) -> f64 {
        let (lo, hi) = (self.lo, self.hi);
        self.unscaled(lo + (hi - lo) * k as f64 / n as f64)
    }
    /// The q-quantile of the feasible values (upper edge of the bin where it falls, clamped to
    /// the observed feasible range).
    fn quantile(&self, q: f64, total: u64) -> f64 {
        let want = (q * total as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (k, &c) in self.feasible.iter().enumerate() {
            seen += c;
            if seen >= want {
                // `max` then `min`, not `clamp`: no panic when no finite feasible value widened
                // the range (its ends then stay ±inf); callers keep values finite anyway.
                return self.edge(k + 1, FINE_BINS).max(self.feasible_min).min(self.feasible_max);
            }
        }
        self.feasible_max
    }
}

/// The feasible region of a study's points, accumulated in two passes over them: first the
/// range of each variable ([`Region::widen`]), then the counts ([`Region::count`]) in bins of
/// those ranges. Either pass may be split over threads and merged ([`Region::merge`]): the
/// result does not depend on the order of the points, so a streamed study accumulates it as it
/// solves, with no second reading of `results.csv`.
#[derive(Debug, Clone)]
pub struct Region {
    axes: Vec<Axis>,
    all: u64,
    feasible: u64,
}

impl Region {
    /// Empty accumulators for the variables `names` (CSV column names, units included).
    pub fn new(names: &[String]) -> Self {
        let axes = names
            .iter()
            .map(|name| Axis {
                name: name.clone(),
                min: f64::INFINITY,
                max: f64::NEG_INFINITY,
                feasible_min: f64::INFINITY,
                feasible_max: f64::NEG_INFINITY,
                log: false,
                lo: 0.0,
                hi: 0.0,
                all: vec![0; FINE_BINS],
                feasible: vec![0; FINE_BINS],
                bins: BitsMemo::default(),
            })
            .collect();
        Region { axes, all: 0, feasible: 0 }
    }

    /// Pass 1: widens each variable's range to a point's values (in `names` order).
    pub fn widen(&mut self, values: impl IntoIterator<Item = f64>) {
        for (a, x) in self.axes.iter_mut().zip(values) {
            a.min = a.min.min(x);
            a.max = a.max.max(x);
        }
    }

    /// Pass 1 for some columns: widens the ranges of the variables from `first` on to `values`.
    pub fn widen_columns(&mut self, first: usize, values: &[f64]) {
        for (a, &x) in self.axes.iter_mut().skip(first).zip(values) {
            a.min = a.min.min(x);
            a.max = a.max.max(x);
        }
    }

    /// Ends pass 1: each variable is binned in log10 if its values are all positive and span
    /// more than a decade, else linearly.
    pub fn fix_scales(&mut self) {
        for a in &mut self.axes {
            a.log = a.min > 0.0 && a.max > 10.0 * a.min;
            (a.lo, a.hi) = (a.scaled(a.min), a.scaled(a.max));
            a.bins.clear();
        }
    }

    /// Pass 2: counts a point with `values` (in `names` order) that is `feasible` or not.
    pub fn count(&mut self, values: impl IntoIterator<Item = f64>, feasible: bool) {
        self.all += 1;
        self.feasible += u64::from(feasible);
        for (a, x) in self.axes.iter_mut().zip(values) {
            let k = a.fine_bin(x);
            a.all[k] += 1;
            if feasible {
                a.feasible[k] += 1;
                a.feasible_min = a.feasible_min.min(x);
                a.feasible_max = a.feasible_max.max(x);
            }
        }
    }

    /// Adds what `other` (the same variables; in pass 2, the same scales) accumulated.
    pub fn merge(&mut self, other: &Region) {
        self.all += other.all;
        self.feasible += other.feasible;
        for (a, b) in self.axes.iter_mut().zip(&other.axes) {
            a.min = a.min.min(b.min);
            a.max = a.max.max(b.max);
            a.feasible_min = a.feasible_min.min(b.feasible_min);
            a.feasible_max = a.feasible_max.max(b.feasible_max);
            a.all.iter_mut().zip(&b.all).for_each(|(x, y)| *x += y);
            a.feasible.iter_mut().zip(&b.feasible).for_each(|(x, y)| *x += y);
        }
    }

    /// Points counted in pass 2, and of them feasible.
    pub fn counts(&self) -> (u64, u64) {
        (self.feasible, self.all)
    }

    /// Writes `feasible.csv` and `feasible_marginals.csv` into `dir`; returns the number of
    /// feasible points and of all points.
    pub fn write(&self, dir: &Path) -> Result<(u64, u64), ModelError> {
        for (name, text) in self.files() {
            write_atomic(&dir.join(name), text.as_bytes())?;
        }
        Ok((self.feasible, self.all))
    }

    /// The contents of `feasible.csv` and `feasible_marginals.csv`, with their names, for a
    /// caller that writes them along with other files (`merge`: all or none).
    pub fn files(&self) -> [(&'static str, String); 2] {
        let (all, feasible) = (self.all, self.feasible);
        let header = ["variable", "points", "feasible", "fraction", "min", "q05", "median", "q95", "max", "scale"];
        let summary = self.axes.iter().map(|a| {
            // No feasible value, or none finite (which callers refuse): empty cells, not ±inf.
            let known = feasible > 0 && a.feasible_min <= a.feasible_max;
            let q = |p| if known { format!("{:e}", a.quantile(p, feasible)) } else { String::new() };
            vec![
                a.name.clone(),
                all.to_string(),
                feasible.to_string(),
                format!("{:e}", feasible as f64 / all.max(1) as f64),
                if known { format!("{:e}", a.feasible_min) } else { String::new() },
                q(0.05),
                q(0.5),
                q(0.95),
                if known { format!("{:e}", a.feasible_max) } else { String::new() },
                (if a.log { "log10" } else { "linear" }).to_string(),
            ]
        });
        let summary_text = csv_text(&header, summary);
        let header = ["variable", "bin_from", "bin_to", "points", "feasible", "fraction"];
        let mut marginals = Vec::new();
        for a in &self.axes {
            let per = FINE_BINS / BINS;
            // No point widened the range (an empty table): no edges, rather than NaN.
            let edge = |k| if a.min <= a.max { format!("{:e}", a.edge(k, FINE_BINS)) } else { String::new() };
            for b in 0..BINS {
                let (pts, ok): (u64, u64) = (b * per..(b + 1) * per)
                    .map(|k| (a.all[k], a.feasible[k]))
                    .fold((0, 0), |s, x| (s.0 + x.0, s.1 + x.1));
                marginals.push(vec![
                    a.name.clone(),
                    edge(b * per),
                    edge((b + 1) * per),
                    pts.to_string(),
                    ok.to_string(),
                    if pts > 0 { format!("{:e}", ok as f64 / pts as f64) } else { String::new() },
                ]);
            }
        }
        [("feasible.csv", summary_text), ("feasible_marginals.csv", csv_text(&header, marginals))]
    }
}

/// Calls `each(inputs, feasible)` for every row of a `results.csv`: the first `n` columns
/// after `point`, which must be finite numbers, and the last, `feasible`, which must be `true`
/// or `false`. A bad cell is refused with its line and column, never quoted; `hint` says how
/// to rewrite the file.
fn rows(path: &Path, n: usize, hint: &str, each: &mut dyn FnMut(&[f64], bool)) -> Result<(), ModelError> {
    let io = |source| ModelError::Io { path: path.to_path_buf(), source };
    let at = |line: usize, message: String| ModelError::Invalid {
        path: path.display().to_string(),
        location: format!("line {line}"),
        message: format!("{message}; {hint}"),
    };
    let mut reader = BufReader::new(std::fs::File::open(path).map_err(io)?);
    let mut line = String::new();
    reader.read_line(&mut line).map_err(io)?;
    let names: Vec<String> = line.trim_end().split(',').map(str::to_string).collect();
    if names.len() < n + 2 || names.last().is_none_or(|c| c != "feasible") {
        return Err(at(1, format!("the header has no {n} input columns after `point` and `feasible` last")));
    }
    let mut values = Vec::with_capacity(n);
    for number in 2.. {
        line.clear();
        if reader.read_line(&mut line).map_err(io)? == 0 {
            return Ok(());
        }
        let row = line.strip_suffix('\n').unwrap_or(&line);
        values.clear();
        let mut cells = row.split(',');
        cells.next();
        for name in &names[1..=n] {
            match cells.next().map(str::parse::<f64>) {
                Some(Ok(v)) if v.is_finite() => values.push(v),
                _ => return Err(at(number, format!("column {}: not a finite number", column_label(name)))),
            }
        }
        let feasible = match row.rsplit(',').next() {
            Some("true") => true,
            Some("false") => false,
            _ => return Err(at(number, "column `feasible`: neither true nor false".into())),
        };
        each(&values, feasible);
    }
    Ok(())
}

/// A column named in an error: its header name when that is a plain name (letters, digits,
/// `_`, `.`, `-`), else only "of the header", so that an odd file's text is not echoed.
pub fn column_label(name: &str) -> String {
    let plain = !name.is_empty()
        && name.len() <= 64
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b'-'));
    if plain { format!("`{name}`") } else { "(an odd name in the header)".into() }
}

/// Writes `feasible.csv` and `feasible_marginals.csv` for the variables `names` (the first
/// columns after `point` of `results`, with their units' CSV suffixes already in `names`),
/// reading `results` twice. Returns the number of feasible points and of all points.
pub fn write(results: &Path, names: &[String], dir: &Path) -> Result<(u64, u64), ModelError> {
    region_of(&[results.to_path_buf()], Format::Csv, names, "run the study again")?.write(dir)
}

/// As [`write()`], for a `results.parquet` (the same region: the file holds the same values).
pub fn write_parquet(results: &Path, names: &[String], dir: &Path) -> Result<(u64, u64), ModelError> {
    region_of(&[results.to_path_buf()], Format::Parquet, names, "run the study again")?.write(dir)
}

/// The feasible region of the variables `names` over the rows of the results `tables` (in
/// `format`, read in order, twice: ranges, then counts), as of one table holding all their
/// rows: `merge` reads it from its shards. Every input cell must be a finite number and every
/// `feasible` cell a boolean; a bad one is refused naming its table, row and column, with
/// `hint` saying how to rewrite it.
pub fn region_of(tables: &[PathBuf], format: Format, names: &[String], hint: &str) -> Result<Region, ModelError> {
    let rows = |each: &mut dyn FnMut(&[f64], bool)| -> Result<(), ModelError> {
        for table in tables {
            match format {
                Format::Csv => rows(table, names.len(), hint, each)?,
                Format::Parquet => super::columnar::for_each_row(table, names.len(), hint, &mut *each)?,
            }
        }
        Ok(())
    };
    let mut region = Region::new(names);
    rows(&mut |v, _| region.widen(v.iter().copied()))?;
    region.fix_scales();
    rows(&mut |v, ok| region.count(v.iter().copied(), ok))?;
    Ok(region)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_marginals_of_a_known_region() {
        // x uniform on 1..=1000 (log-spaced range), feasible where x > 500: half the points,
        // median of the feasible ≈ 750, every marginal bin below 500 empty of feasible points.
        let dir = std::env::temp_dir().join(format!("feasible-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut csv = String::from("point,x_m,feasible\n");
        for i in 1..=1000 {
            csv += &format!("{},{}e0,{}\n", i - 1, i, i > 500);
        }
        std::fs::write(dir.join("results.csv"), csv).unwrap();
        let (ok, all) = write(&dir.join("results.csv"), &["x_m".into()], &dir).unwrap();
        assert_eq!((ok, all), (500, 1000));
        let text = std::fs::read_to_string(dir.join("feasible.csv")).unwrap();
        let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        let num = |k: usize| row[k].parse::<f64>().unwrap();
        assert_eq!((num(4), num(8)), (501.0, 1000.0));
        // Quantile resolution: one fine bin of log10(1000)/4096 ≈ 0.17 % of the value.
        assert!((num(6) / 750.0 - 1.0).abs() < 0.005, "median {}", num(6));
        assert_eq!(row[9], "log10");
        let marg = std::fs::read_to_string(dir.join("feasible_marginals.csv")).unwrap();
        // Bins 0..=7 in log10 end at 10^2.4 ≈ 251: no feasible point there.
        for line in marg.lines().skip(1).take(8) {
            assert!(line.contains(",0,"), "{line}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_region_without_finite_values_writes_empty_cells_not_nan_and_does_not_panic() {
        // NaN values (which callers refuse before counting) leave the feasible range at
        // (inf, -inf): the quantiles' clamp to it panicked.
        let mut region = Region::new(&["x_m".into()]);
        region.widen([f64::NAN]);
        region.fix_scales();
        region.count([f64::NAN], true);
        let [(_, summary), (_, marginals)] = region.files();
        for text in [&summary, &marginals] {
            assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
        }
        // An empty region too: no point, no edges.
        let mut region = Region::new(&["x_m".into()]);
        region.fix_scales();
        let [(_, summary), (_, marginals)] = region.files();
        assert!(!summary.contains("NaN") && !marginals.contains("NaN"), "{summary}{marginals}");
    }

    #[test]
    fn reading_back_refuses_a_cell_that_is_not_a_finite_number_without_quoting_it() {
        /// Removed when dropped, also when an assertion fails.
        struct Tmp(std::path::PathBuf);
        impl Drop for Tmp {
            fn drop(&mut self) {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
        let tmp = Tmp(std::env::temp_dir().join(format!("feasible-bad-cell-{}", std::process::id())));
        let dir = &tmp.0;
        std::fs::create_dir_all(dir).unwrap();
        let results = dir.join("results.csv");
        for (x, feasible) in [("SECRETCELL", "true"), ("NaN", "true"), ("inf", "false"), ("2e0", "SECRETCELL")] {
            let csv = format!("point,x_m,feasible\n0,1e0,true\n1,{x},{feasible}\n");
            std::fs::write(&results, csv).unwrap();
            let err = write(&results, &["x_m".into()], dir).unwrap_err().to_string();
            let column = if x == "2e0" { "`feasible`" } else { "`x_m`" };
            assert!(err.contains("line 3") && err.contains(column), "{err}");
            assert!(!err.contains("SECRETCELL") && !dir.join("feasible.csv").exists(), "{err}");
        }
    }
}
