//! The points of a study, generated on demand: a study of 10⁸ points holds its axes' values,
//! not 10⁸ point records. Point `i` is computed from `i` alone (mixed-radix digits of a grid),
//! so any slice (a shard, a chunk of a streaming run) costs only its own points.

use super::GridPoint;

/// One value of one axis: its variables' values and the parameter overrides they imply (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct AxisValue {
    /// The axis's variables at this value (one, or two for a coupled axis).
    pub vars: Vec<f64>,
    /// The parameter overrides (index, SI value).
    pub overrides: Vec<(usize, f64)>,
}

/// A sampled range: `from` to `to`, uniform in the value or in its log10.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower end (SI).
    pub from: f64,
    /// Upper end (SI).
    pub to: f64,
    /// Uniform in log10 (both ends > 0).
    pub log: bool,
}

impl Range {
    /// The value at `u` in [0, 1).
    fn at(&self, u: f64) -> f64 {
        if self.log {
            let (a, b) = (self.from.log10(), self.to.log10());
            10f64.powf(a + (b - a) * u).clamp(self.from, self.to)
        } else {
            (self.from + (self.to - self.from) * u).clamp(self.from, self.to)
        }
    }
}

/// One axis of a sampled design.
#[derive(Debug, Clone, PartialEq)]
pub enum SampledAxis {
    /// Parameter #`param` over `range`.
    Param {
        /// Parameter index.
        param: usize,
        /// Its range.
        range: Range,
    },
    /// Parameters `a`, `b` through their sum and ratio, each sampled over its range.
    SumRatio {
        /// Parameter index of a.
        a: usize,
        /// Parameter index of b.
        b: usize,
        /// Range of a + b.
        sum: Range,
        /// Range of a / b.
        ratio: Range,
    },
}

/// How a sampled design draws its unit coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// Independent uniform draws.
    Random,
    /// A Latin hypercube: one draw per stratum and axis.
    LatinHypercube,
    /// An Owen-scrambled Sobol sequence.
    Sobol,
    /// Saltelli's design over this many inputs (sampled dimensions) k: base point j gives
    /// k + 2 consecutive points, A_j, B_j and AB_j^(i) for i = 1..k (A_j with input i from B_j),
    /// A and B independent uniform draws. See [`super::sensitivity`].
    Saltelli(usize),
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    Grid {
        axes: Vec<Vec<AxisValue>>,
        /// Points per step of each axis (the product of the later axes' lengths).
        strides: Vec<usize>,
    },
    Sampled {
        sampling: Sampling,
        seed: u64,
        axes: Vec<SampledAxis>,
    },
    /// Rows held in memory.
    Rows(Vec<AxisValue>),
    /// A table's rows (read from a file), flat: row i is `values[i c..(i + 1) c]` for the c
    /// parameters `columns`, each value both a variable and an override. Eight bytes a value,
    /// where a row of its own would take two allocations.
    Table {
        columns: Vec<usize>,
        values: Vec<f64>,
    },
}

/// The points of a study, in order: a grid (the Cartesian product of the axes, first axis
/// slowest), a sampled design, or the rows of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct Points {
    /// The study's fixed values that no axis overrides, applied first at every point.
    fixed: Vec<(usize, f64)>,
    kind: Kind,
    /// Number of points.
    len: usize,
}

impl Default for Points {
    fn default() -> Self {
        Points { fixed: Vec::new(), kind: Kind::Rows(Vec::new()), len: 0 }
    }
}

/// Drops the fixed values of parameters that `varied` sets.
fn unvaried(fixed: Vec<(usize, f64)>, varied: &[usize]) -> Vec<(usize, f64)> {
    fixed.into_iter().filter(|(i, _)| !varied.contains(i)).collect()
}

impl Points {
    /// The grid over `axes` (each non-empty; their product must fit in `usize`, which the caller
    /// checks), with `fixed` values applied first at every point (unless an axis sets them).
    pub(crate) fn grid(fixed: Vec<(usize, f64)>, axes: Vec<Vec<AxisValue>>) -> Self {
        let varied: Vec<usize> = axes.iter().flat_map(|a| a[0].overrides.iter().map(|(j, _)| *j)).collect();
        let mut strides = vec![1; axes.len()];
        for k in (0..axes.len().saturating_sub(1)).rev() {
            strides[k] = strides[k + 1] * axes[k + 1].len();
        }
        let len = axes.iter().map(Vec::len).product();
        Points { fixed: unvaried(fixed, &varied), kind: Kind::Grid { axes, strides }, len }
    }

    /// `len` points sampled over `axes`.
    pub(crate) fn sampled(
        fixed: Vec<(usize, f64)>,
        sampling: Sampling,
        seed: u64,
        len: usize,
        axes: Vec<SampledAxis>,
    ) -> Self {
        let varied: Vec<usize> = axes
            .iter()
            .flat_map(|a| match *a {
                SampledAxis::Param { param, .. } => vec![param],
                SampledAxis::SumRatio { a, b, .. } => vec![a, b],
            })
            .collect();
        Points { fixed: unvaried(fixed, &varied), kind: Kind::Sampled { sampling, seed, axes }, len }
    }

    /// The given rows (each with the same variables and overridden parameters), after the
    /// `fixed` values (index, SI value) that no row overrides.
    pub fn rows(fixed: Vec<(usize, f64)>, rows: Vec<AxisValue>) -> Self {
        let varied: Vec<usize> =
            rows.first().map(|r| r.overrides.iter().map(|(j, _)| *j).collect()).unwrap_or_default();
        Points { fixed: unvaried(fixed, &varied), len: rows.len(), kind: Kind::Rows(rows) }
    }

    /// The rows of a table (`values` row after row, one value per parameter of `columns`, SI;
    /// each is a variable and an override), after the `fixed` values that no column sets.
    pub fn table(fixed: Vec<(usize, f64)>, columns: Vec<usize>, values: Vec<f64>) -> Self {
        let len = if columns.is_empty() { 0 } else { values.len() / columns.len() };
        Points { fixed: unvaried(fixed, &columns), kind: Kind::Table { columns, values }, len }
    }

    /// How many distinct values variable `var` takes over the points: from its axis for a grid,
    /// counted for rows; None for a sampled design (its points are scattered) or no such
    /// variable.
    pub fn distinct_values(&self, var: usize) -> Option<usize> {
        let mut column: Vec<f64> = match &self.kind {
            Kind::Grid { axes, .. } => {
                // Variables are numbered axis after axis (a coupled axis has two).
                let mut first = 0;
                let mut found = None;
                for axis in axes {
                    let width = axis.first().map_or(0, |v| v.vars.len());
                    if var < first + width {
                        found = Some(axis.iter().map(|v| v.vars[var - first]).collect());
                        break;
                    }
                    first += width;
                }
                found?
            }
            Kind::Rows(rows) => rows.iter().map(|r| r.vars.get(var).copied()).collect::<Option<_>>()?,
            Kind::Table { columns, values } => {
                (var < columns.len()).then(|| values.iter().skip(var).step_by(columns.len()).copied().collect())?
            }
            Kind::Sampled { .. } => return None,
        };
        column.sort_by(f64::total_cmp);
        column.dedup();
        Some(column.len())
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Point `i` (0-based), or None past the end.
    pub fn get(&self, i: usize) -> Option<GridPoint> {
        let mut p = GridPoint { vars: Vec::new(), overrides: Vec::new() };
        (i < self.len).then(|| {
            self.fill(i, &mut p);
            p
        })
    }

    /// Writes point `i` (< [`Points::len`]) into `p`, reusing its buffers (no allocation once
    /// they have grown to size).
    pub fn fill(&self, i: usize, p: &mut GridPoint) {
        debug_assert!(i < self.len);
        p.vars.clear();
        p.overrides.clear();
        p.overrides.extend_from_slice(&self.fixed);
        // Most axis values hold one variable and one override: a push, not a memcpy call.
        let mut push = |v: &AxisValue| {
            match v.vars.as_slice() {
                [x] => p.vars.push(*x),
                xs => p.vars.extend_from_slice(xs),
            }
            match v.overrides.as_slice() {
                [o] => p.overrides.push(*o),
                os => p.overrides.extend_from_slice(os),
            }
        };
        match &self.kind {
            // Mixed-radix digits, last axis fastest: one division per axis (none for a stride
            // of 1), where `(i / stride) % len` takes two.
            Kind::Grid { axes, strides } => {
                let mut rest = i;
                for (axis, &stride) in axes.iter().zip(strides) {
                    let digit = if stride == 1 { rest } else { rest / stride };
                    rest -= digit * stride;
                    push(&axis[digit]);
                }
            }
            Kind::Rows(rows) => push(&rows[i]),
            Kind::Table { columns, values } => {
                let row = &values[i * columns.len()..(i + 1) * columns.len()];
                p.vars.extend_from_slice(row);
                p.overrides.extend(columns.iter().copied().zip(row.iter().copied()));
            }
            Kind::Sampled { sampling, seed, axes } => {
                let mut dim = 0u64;
                let mut unit = || {
                    dim += 1;
                    unit_coordinate(*sampling, *seed, i as u64, self.len as u64, dim - 1)
                };
                for axis in axes {
                    match *axis {
                        SampledAxis::Param { param, range } => {
                            let x = range.at(unit());
                            p.vars.push(x);
                            p.overrides.push((param, x));
                        }
                        SampledAxis::SumRatio { a, b, sum, ratio } => {
                            let (s, r) = (sum.at(unit()), ratio.at(unit()));
                            p.vars.extend([s, r]);
                            p.overrides.extend([(a, s * r / (1.0 + r)), (b, s / (1.0 + r))]);
                        }
                    }
                }
            }
        }
    }

    /// For a grid: calls `visit(column, vars)` for each value that an axis takes at the points
    /// in `range` (each such value at least once, in no set order; `column` is the index of the
    /// axis's first variable among all variables), and returns true. Other designs visit
    /// nothing and return false. The values a point loop would see, in O(axis lengths): the
    /// points of a range take the quotients `i / stride` of an axis from `start / stride` to
    /// `(end − 1) / stride`, and its values are those quotients modulo the axis length.
    pub fn visit_grid_values(&self, range: std::ops::Range<usize>, mut visit: impl FnMut(usize, &[f64])) -> bool {
        let Kind::Grid { axes, strides } = &self.kind else { return false };
        if range.is_empty() {
            return true;
        }
        let mut column = 0;
        for (axis, &stride) in axes.iter().zip(strides) {
            let (first, last) = (range.start / stride, (range.end - 1) / stride);
            let count = (last - first + 1).min(axis.len());
            for q in first..first + count {
                visit(column, &axis[q % axis.len()].vars);
            }
            column += axis.first().map_or(0, |v| v.vars.len());
        }
        true
    }

    /// The first point, or None when there are none.
    pub fn first(&self) -> Option<GridPoint> {
        self.get(0)
    }

    /// The points in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = GridPoint> + '_ {
        (0..self.len).map(|i| self.get(i).expect("in range"))
    }
}

impl<'a> IntoIterator for &'a Points {
    type Item = GridPoint;
    type IntoIter = Box<dyn ExactSizeIterator<Item = GridPoint> + 'a>;
    fn into_iter(self) -> Self::IntoIter {
        Box::new(self.iter())
    }
}

/// SplitMix64's finaliser: a bijective 64-bit mix (Steele, Lea & Flood 2014).
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A uniform draw in [0, 1) (53 bits) keyed by (seed, point, dimension, stream): counter-based,
/// so that any point is drawn without the ones before it.
fn draw(seed: u64, point: u64, dim: u64, stream: u64) -> f64 {
    let h = mix64(mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15) ^ point) ^ (dim << 8 | stream));
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Coordinate `dim` of point `i` of `n`, in [0, 1).
fn unit_coordinate(sampling: Sampling, seed: u64, i: u64, n: u64, dim: u64) -> f64 {
    match sampling {
        Sampling::Random => draw(seed, i, dim, 0),
        // Index and dimension fit u32: checked when the study is read (< 2³² points, ≤ 256
        // inputs). The seed is mixed down to the crate's 32 bits.
        Sampling::Sobol => f64::from(sobol_burley::sample(i as u32, dim as u32, mix64(seed) as u32)),
        Sampling::Saltelli(k) => {
            let (k, block) = (k as u64, k as u64 + 2);
            let (j, role) = (i / block, i % block);
            let from_b = role == 1 || role == 2 + dim;
            draw(seed, j, if from_b { dim + k } else { dim }, 0)
        }
        Sampling::LatinHypercube => {
            // Each axis visits every stratum once, in a keyed pseudo-random order.
            let key = mix64(seed ^ mix64(dim + 1)) as u32;
            let stratum = permute(i as u32, n as u32, key);
            (f64::from(stratum) + draw(seed, i, dim, 1)) / n as f64
        }
    }
}

/// Element `i` of a keyed pseudo-random permutation of 0..n (n ≥ 1, i < n): Kensler's hash
/// permutation ("Correlated Multi-Jittered Sampling", Pixar 2013), each step a bijection of
/// the bits below the mask, with cycle walking into 0..n.
fn permute(mut i: u32, n: u32, key: u32) -> u32 {
    let mut w = n.wrapping_sub(1);
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= key;
        i = i.wrapping_mul(0xe170_893d);
        i ^= key >> 16;
        i ^= (i & w) >> 4;
        i ^= key >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= key >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | key >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            break;
        }
    }
    ((u64::from(i) + u64::from(key)) % u64::from(n)) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_permutation_is_a_permutation() {
        for n in [1u32, 2, 3, 7, 64, 100, 1000, 4097] {
            for key in [0u32, 1, 0xdead_beef] {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let j = permute(i, n, key) as usize;
                    assert!(!seen[j], "n = {n}, key = {key}: {j} twice");
                    seen[j] = true;
                }
            }
        }
    }

    /// The values a grid's axes take over any range of points, as `visit_grid_values` lists
    /// them, are the set the points themselves hold (a second method: filling every point).
    #[test]
    fn a_grids_values_over_a_range_are_those_of_its_points() {
        let axis = |n: usize, vars: usize, base: f64| -> Vec<AxisValue> {
            (0..n)
                .map(|k| AxisValue {
                    vars: (0..vars).map(|v| base + (k * 10 + v) as f64).collect(),
                    overrides: vec![(0, k as f64)],
                })
                .collect()
        };
        let p = Points::grid(vec![], vec![axis(3, 1, 100.0), axis(4, 2, 200.0), axis(5, 1, 300.0)]);
        let n = p.len();
        let mut point = GridPoint { vars: Vec::new(), overrides: Vec::new() };
        for start in 0..n {
            for end in start..=n {
                let mut expected: Vec<(usize, u64)> = Vec::new();
                for i in start..end {
                    p.fill(i, &mut point);
                    expected.extend(point.vars.iter().enumerate().map(|(c, x)| (c, x.to_bits())));
                }
                let mut visited: Vec<(usize, u64)> = Vec::new();
                assert!(p.visit_grid_values(start..end, |column, vars| {
                    visited.extend(vars.iter().enumerate().map(|(c, x)| (column + c, x.to_bits())))
                }));
                for list in [&mut expected, &mut visited] {
                    list.sort_unstable();
                    list.dedup();
                }
                assert_eq!(visited, expected, "points {start}..{end}");
            }
        }
        let sampled = Points::sampled(vec![], Sampling::Random, 1, 10, vec![]);
        assert!(!sampled.visit_grid_values(0..10, |_, _| panic!("a sampled design has no axes to visit")));
    }

    #[test]
    fn a_latin_hypercube_fills_every_stratum_of_every_axis_once() {
        let range = Range { from: 1e2, to: 1e7, log: true };
        let axes = vec![
            SampledAxis::Param { param: 0, range },
            SampledAxis::Param { param: 1, range: Range { from: -1.0, to: 1.0, log: false } },
        ];
        let n = 500;
        let p = Points::sampled(vec![], Sampling::LatinHypercube, 7, n, axes.clone());
        for (axis, r) in [(0, range), (1, Range { from: -1.0, to: 1.0, log: false })] {
            let mut hit = vec![0; n];
            for q in p.iter() {
                let x = q.vars[axis];
                let u = if r.log { (x.log10() - 2.0) / 5.0 } else { (x + 1.0) / 2.0 };
                hit[((u * n as f64) as usize).min(n - 1)] += 1;
            }
            assert!(hit.iter().all(|&h| h == 1), "axis {axis}: strata hit {:?}", &hit[..10]);
        }
        // Reproducible from the seed, point by point; another seed gives other points.
        assert_eq!(p.get(123), Points::sampled(vec![], Sampling::LatinHypercube, 7, n, axes.clone()).get(123));
        assert_ne!(p.get(123), Points::sampled(vec![], Sampling::LatinHypercube, 8, n, axes).get(123));
    }

    #[test]
    fn random_draws_are_uniform_and_inside_the_range() {
        let range = Range { from: 2.0, to: 5.0, log: false };
        let p = Points::sampled(vec![], Sampling::Random, 1, 100_000, vec![SampledAxis::Param { param: 0, range }]);
        let xs: Vec<f64> = p.iter().map(|q| q.vars[0]).collect();
        assert!(xs.iter().all(|x| (2.0..=5.0).contains(x)));
        // Mean of U(2, 5) is 3.5 with standard error 3/sqrt(12 * 1e5) ≈ 0.0027: 5 σ = 0.014.
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!((mean - 3.5).abs() < 0.014, "{mean}");
    }

    #[test]
    fn scrambled_sobol_points_are_a_net_and_integrate_better_than_random() {
        let unit = Range { from: 0.0, to: 1.0, log: false };
        let axes = vec![SampledAxis::Param { param: 0, range: unit }, SampledAxis::Param { param: 1, range: unit }];
        // The first 2^m points of a (scrambled) Sobol sequence are a (0, m, 2)-net in its first
        // two dimensions: every dyadic box of area 2^-m (2^a × 2^(m-a) cells) holds exactly one
        // point. Random points fail this for any m ≥ 2 with near certainty.
        let m = 8;
        let n = 1usize << m;
        let p = Points::sampled(vec![], Sampling::Sobol, 3, n, axes.clone());
        let pts: Vec<(f64, f64)> = p.iter().map(|q| (q.vars[0], q.vars[1])).collect();
        for a in 0..=m {
            let mut hit = vec![0; n];
            for &(x, y) in &pts {
                let (i, j) = ((x * (1 << a) as f64) as usize, (y * (1 << (m - a)) as f64) as usize);
                hit[(i << (m - a)) | j] += 1;
            }
            assert!(hit.iter().all(|&h| h == 1), "2^{a} × 2^{} boxes: not one point each", m - a);
        }
        // ∫∫ x y dx dy = 1/4 from 2^14 points: random draws err by about σ/√n = 0.0017; a
        // scrambled Sobol net by O(n^-1.5 log n) — 1e-4 leaves a wide margin either way.
        let big = Points::sampled(vec![], Sampling::Sobol, 3, 1 << 14, axes.clone());
        let mean = big.iter().map(|q| q.vars[0] * q.vars[1]).sum::<f64>() / (1 << 14) as f64;
        assert!((mean - 0.25).abs() < 1e-4, "{mean}");
        // Reproducible; another seed scrambles differently.
        assert_eq!(p.get(77), Points::sampled(vec![], Sampling::Sobol, 3, n, axes.clone()).get(77));
        assert_ne!(p.get(77), Points::sampled(vec![], Sampling::Sobol, 4, n, axes).get(77));
    }

    fn axis(param: usize, values: &[f64]) -> Vec<AxisValue> {
        values.iter().map(|&x| AxisValue { vars: vec![x], overrides: vec![(param, x)] }).collect()
    }

    #[test]
    fn grid_order_is_first_axis_slowest_and_fixed_values_yield_to_axes() {
        let p = Points::grid(vec![(0, 9.0), (5, 7.0)], vec![axis(0, &[1.0, 2.0]), axis(1, &[10.0, 20.0, 30.0])]);
        assert_eq!(p.len(), 6);
        let vars: Vec<Vec<f64>> = p.iter().map(|q| q.vars).collect();
        assert_eq!(vars[0], [1.0, 10.0]);
        assert_eq!(vars[2], [1.0, 30.0]);
        assert_eq!(vars[3], [2.0, 10.0]);
        // Parameter 0 is varied, so its fixed value is dropped; parameter 5 stays, first.
        assert_eq!(p.get(4).unwrap().overrides, [(5, 7.0), (0, 2.0), (1, 20.0)]);
        assert_eq!(p.get(6), None);
    }

    #[test]
    fn grid_points_are_the_nested_loops_in_axis_order() {
        // Axis lengths 3, 1, 4, 2: a length-1 axis in between gives an inner stride equal to
        // an outer one's, the case where a digit is the whole remaining index.
        let lens = [3usize, 1, 4, 2];
        let axes: Vec<Vec<AxisValue>> = lens
            .iter()
            .enumerate()
            .map(|(k, &n)| axis(k, &(0..n).map(|v| (10 * k + v) as f64).collect::<Vec<_>>()))
            .collect();
        let p = Points::grid(vec![], axes);
        let mut expected = Vec::new();
        for a in 0..3 {
            for b in 0..1 {
                for c in 0..4 {
                    for d in 0..2 {
                        expected.push(vec![a as f64, (10 + b) as f64, (20 + c) as f64, (30 + d) as f64]);
                    }
                }
            }
        }
        let vars: Vec<Vec<f64>> = p.iter().map(|q| q.vars).collect();
        assert_eq!(vars, expected);
    }
}
