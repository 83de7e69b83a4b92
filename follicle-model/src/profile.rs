//! Post-processing of a follicle solution: continuous profiles u(x), f(x), r(x) = u − f, the
//! relative displacement at the ring sinus, spring forces, reactions and the shape class.
//!
//! Between two nodes of a beam chain the deflection is the cubic Hermite interpolation of the
//! nodal translations and rotations. With loads only at nodes (springs attach at nodes) that is
//! the exact Euler–Bernoulli solution, not an approximation.

use std::fmt;

use fem_core::{Dof, DofKind, NodeId};
use fem_elements::{hermite_deflection, hermite_deflection_with, hermite_shape};
use serde::Serialize;

use fem_model::plot::{LineFigure, PALETTE, Series};
use fem_model::{Model, ModelError, Solution};

use crate::sections::{follicle_depths, follicles};
pub use fem_model::results::{Reaction, SpringForce, reactions, spring_forces};

/// Number of points of a sampled profile (2 µm spacing over the paper's 1 mm follicle; the
/// landmarks at 0, 0.2, 0.6 and 1 mm fall exactly on samples).
pub const PROFILE_POINTS: usize = 501;

/// Fraction of the follicle length, from the base, on which sign changes of r are counted. The
/// entrance spring k4 pins r ≈ 0 at the apex; its residual near x = L is not a crossing.
pub const SHAPE_WINDOW: f64 = 0.95;

/// Shape class of r(x) by its number of sign changes on [0, 0.95 L) (the paper's Fig 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub enum Shape {
    /// No sign change: the whisker stays on one side.
    #[default]
    C,
    /// One sign change, below the RS.
    S1,
    /// Two sign changes.
    S2,
    /// Three or more sign changes (not seen in the paper).
    Other(usize),
}

impl Shape {
    /// The class for `n` sign changes.
    pub fn from_sign_changes(n: usize) -> Self {
        match n {
            0 => Shape::C,
            1 => Shape::S1,
            2 => Shape::S2,
            n => Shape::Other(n),
        }
    }
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Shape::C => f.write_str("C"),
            Shape::S1 => f.write_str("S1"),
            Shape::S2 => f.write_str("S2"),
            Shape::Other(n) => write!(f, "S{n}"),
        }
    }
}

impl Serialize for Shape {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// The profile sample depths of a chain from `x0` to `x1` (m), into `out`: [`PROFILE_POINTS`]
/// evenly spaced points, both ends included.
pub fn profile_depths_into(x0: f64, x1: f64, out: &mut Vec<f64>) {
    out.clear();
    out.extend((0..PROFILE_POINTS).map(|k| x0 + (x1 - x0) * k as f64 / (PROFILE_POINTS - 1) as f64));
}

/// Number of strict sign changes in `values`, ignoring entries of magnitude at most `tol`.
pub fn sign_changes(values: impl IntoIterator<Item = f64>, tol: f64) -> usize {
    let mut last = 0.0_f64;
    let mut count = 0;
    for v in values {
        if v.abs() <= tol {
            continue;
        }
        if last != 0.0 && (v > 0.0) != (last > 0.0) {
            count += 1;
        }
        last = v;
    }
    count
}

/// A beam chain's nodal positions (m), translations (m) and rotations (rad), base first.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Chain {
    /// Node positions, strictly increasing, in m.
    pub x: Vec<f64>,
    /// Transverse displacements, in m.
    pub u: Vec<f64>,
    /// Rotations, in rad.
    pub theta: Vec<f64>,
}

impl Chain {
    /// Deflections (m) at increasing positions `xs` (m), all inside the chain: one pass over the
    /// segments instead of a search per point (this is the inner loop of every study point).
    pub fn sample(&self, xs: &[f64]) -> Vec<f64> {
        let mut cursor = Cursor::new(self, &[]);
        xs.iter().map(|&x| cursor.at(self, &[], x)).collect()
    }

    /// Segment `i`'s Hermite cubic in power form: (x_i, 1/L, c) with
    /// u = c0 + t (c1 + t (c2 + t c3)), t = (x − x_i)/L.
    fn segment(&self, i: usize) -> Segment {
        let l = self.x[i + 1] - self.x[i];
        let (u0, u1, s0, s1) = (self.u[i], self.u[i + 1], l * self.theta[i], l * self.theta[i + 1]);
        (self.x[i], 1.0 / l, [u0, s0, 3.0 * (u1 - u0) - 2.0 * s0 - s1, 2.0 * (u0 - u1) + s0 + s1])
    }

    /// [`Chain::segment`] `i`, read from `cached` (this chain's segments, formed once) when it
    /// holds them.
    fn segment_from(&self, cached: &[Segment], i: usize) -> Segment {
        match cached.get(i) {
            Some(&segment) => segment,
            None => self.segment(i),
        }
    }

    /// Deflection at `x` (m) by cubic Hermite interpolation; `None` outside the chain.
    pub fn deflection(&self, x: f64) -> Option<f64> {
        let (i, xi, l) = self.locate(x)?;
        Some(hermite_deflection(xi, l, self.nodal(i)))
    }

    /// The segment holding `x` (m) with ξ there and its length (m); `None` outside the chain.
    fn locate(&self, x: f64) -> Option<(usize, f64, f64)> {
        let n = self.x.len();
        if n < 2 || x < self.x[0] || x > self.x[n - 1] {
            return None;
        }
        let i = self.x.partition_point(|&xi| xi <= x).clamp(1, n - 1) - 1;
        let l = self.x[i + 1] - self.x[i];
        Some((i, (x - self.x[i]) / l, l))
    }

    /// Segment `i`'s nodal values [u_i, θ_i, u_i+1, θ_i+1] (m, rad).
    fn nodal(&self, i: usize) -> [f64; 4] {
        [self.u[i], self.theta[i], self.u[i + 1], self.theta[i + 1]]
    }
}

/// [`Chain::deflection`] at one depth for chains whose node positions seldom change (a study's
/// r at the RS, point after point): the segment and its shape functions are kept from the last
/// call with the same depth and positions, so that a call costs a dot product. Bit for bit
/// [`Chain::deflection`]'s values.
#[derive(Debug, Clone, Default)]
pub struct DepthReader {
    depth: f64,
    /// The chain's node positions (m) when the shape was formed; empty before.
    x: Vec<f64>,
    segment: usize,
    shape: [f64; 4],
}

impl DepthReader {
    /// The deflection (m) of `chain` at `depth` (m); `None` outside the chain.
    pub fn deflection(&mut self, chain: &Chain, depth: f64) -> Option<f64> {
        if self.x.is_empty() || depth.to_bits() != self.depth.to_bits() || self.x != chain.x {
            let (i, xi, l) = chain.locate(depth)?;
            self.x.clone_from(&chain.x);
            (self.depth, self.segment, self.shape) = (depth, i, hermite_shape(xi, l).into());
        }
        Some(hermite_deflection_with(&self.shape, chain.nodal(self.segment)))
    }
}

/// `xs.partition_point(below).clamp(lo, hi)` (lo ≤ hi ≤ `xs.len()`) for increasing samples `xs`
/// and a `below` that holds for x less than (or up to) `at` (m): started at the estimate for
/// samples evenly spaced at 1/`inv_dx` and corrected by a step or two (any increasing samples
/// give the same index, only more slowly), where a binary search takes a dozen unpredictable
/// steps.
fn count_below(xs: &[f64], inv_dx: f64, below: impl Fn(f64) -> bool, at: f64, (lo, hi): (usize, usize)) -> usize {
    let estimate = match xs.first() {
        Some(&x0) => (at - x0) * inv_dx,
        None => return lo,
    };
    // The sample just past the estimate is mostly the answer: one comparison on each side
    // confirms it. (`as` saturates and truncates: the floor of a non-negative estimate.)
    let mut k = if estimate >= 0.0 { (estimate as usize).saturating_add(1).clamp(lo, hi) } else { lo };
    while k > lo && !below(xs[k - 1]) {
        k -= 1;
    }
    while k < hi && below(xs[k]) {
        k += 1;
    }
    k
}

/// A segment's cubic in power form, as [`Chain::segment`] forms it: (x_i in m, 1/L in 1/m, c).
type Segment = (f64, f64, [f64; 4]);

/// The segments of both chains of a [`Relative`] as formed once per point by
/// [`Relative::pieces_into`] (bit for bit those [`Chain::segment`] forms), or none (empty
/// slices): each is then formed where it is needed.
#[derive(Debug, Clone, Copy, Default)]
struct Segments<'c> {
    whisker: &'c [Segment],
    wall: &'c [Segment],
}

/// Evaluates a chain at increasing positions, moving segment by segment (one pass for a whole
/// profile). A position on a node belongs to the segment on its left.
#[derive(Debug, Clone, Copy)]
struct Cursor {
    i: usize,
    xi: f64,
    inv_l: f64,
    c: [f64; 4],
}

impl Cursor {
    /// A cursor at the first segment of `chain` (whose segments `cached` holds, if not empty).
    fn new(chain: &Chain, cached: &[Segment]) -> Self {
        let (xi, inv_l, c) = chain.segment_from(cached, 0);
        Self { i: 0, xi, inv_l, c }
    }

    /// The deflection at `x` (m), not below the last position asked for.
    fn at(&mut self, chain: &Chain, cached: &[Segment], x: f64) -> f64 {
        let n = chain.x.len();
        if self.i + 2 < n && x > chain.x[self.i + 1] {
            while self.i + 2 < n && x > chain.x[self.i + 1] {
                self.i += 1;
            }
            (self.xi, self.inv_l, self.c) = chain.segment_from(cached, self.i);
        }
        let t = (x - self.xi) * self.inv_l;
        let c = &self.c;
        c[0] + t * (c[1] + t * (c[2] + t * c[3]))
    }
}

/// r(x) = u(x) − f(x) of a solved follicle, from its whisker and wall chains, as the piecewise
/// cubic it is: its range on an interval comes from the pieces' ends and stationary points, so
/// most questions about the sampled profile are answered without sampling it.
#[derive(Debug, Clone, Copy)]
pub struct Relative<'c> {
    /// The whisker chain (u).
    pub whisker: &'c Chain,
    /// The wall chain (f).
    pub wall: &'c Chain,
}

/// The power-form cubic c on t ∈ [0, 1], restated on s ∈ [0, 1] with t = α + β s
/// (a Taylor shift: the coefficients are c(α), β c′(α), β² c″(α)/2, β³ c3).
fn shifted(c: &[f64; 4], alpha: f64, beta: f64) -> [f64; 4] {
    let a = alpha;
    let d0 = c[0] + a * (c[1] + a * (c[2] + a * c[3]));
    let d1 = c[1] + a * (2.0 * c[2] + 3.0 * a * c[3]);
    let d2 = c[2] + 3.0 * a * c[3];
    [d0, beta * d1, beta * beta * d2, beta * beta * beta * c[3]]
}

/// Smallest and largest value of the cubic d on s ∈ [0, 1]: at the ends or a stationary point.
fn cubic_range(d: &[f64; 4]) -> (f64, f64) {
    let value = |s: f64| d[0] + s * (d[1] + s * (d[2] + s * d[3]));
    let (v0, v1) = (d[0], d[0] + d[1] + d[2] + d[3]);
    let (mut lo, mut hi) = (v0.min(v1), v0.max(v1));
    // d′(s) = d1 + 2 d2 s + 3 d3 s²; the stable quadratic formula gives both roots (or the one
    // root of a linear d′) without cancellation.
    let (qa, qb, qc) = (3.0 * d[3], 2.0 * d[2], d[1]);
    let disc = qb * qb - 4.0 * qa * qc;
    if disc >= 0.0 {
        let q = -0.5 * (qb + qb.signum() * disc.sqrt());
        for s in [q / qa, qc / q] {
            if s > 0.0 && s < 1.0 {
                let v = value(s);
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    (lo, hi)
}

impl Relative<'_> {
    /// The pieces of [a, b] between breakpoints of either chain, each as (start, end, the
    /// segments (whisker, wall) holding it, r in power form on s ∈ [0, 1]), for a ≤ b inside
    /// both chains.
    fn pieces(&self, cached: Segments<'_>, a: f64, b: f64, mut visit: impl FnMut(f64, f64, (usize, usize), [f64; 4])) {
        let (w, f) = (self.whisker, self.wall);
        let (mut i, mut j) = (0, 0);
        // The segments holding a: the last whose left end is at most a (clamped to the chain).
        while i + 2 < w.x.len() && w.x[i + 1] <= a {
            i += 1;
        }
        while j + 2 < f.x.len() && f.x[j + 1] <= a {
            j += 1;
        }
        let mut p = a;
        loop {
            let q = b.min(w.x[i + 1]).min(f.x[j + 1]).max(p);
            visit(p, q, (i, j), self.piece(cached, i, j, p, q));
            if q >= b {
                break;
            }
            if i + 2 < w.x.len() && w.x[i + 1] <= q {
                i += 1;
            }
            if j + 2 < f.x.len() && f.x[j + 1] <= q {
                j += 1;
            }
            p = q;
        }
    }

    /// r on [p, q] in power form on s ∈ [0, 1], from whisker segment i and wall segment j.
    fn piece(&self, cached: Segments<'_>, i: usize, j: usize, p: f64, q: f64) -> [f64; 4] {
        let (xu, inv_u, cu) = self.whisker.segment_from(cached.whisker, i);
        let (xf, inv_f, cf) = self.wall.segment_from(cached.wall, j);
        let du = shifted(&cu, (p - xu) * inv_u, (q - p) * inv_u);
        let df = shifted(&cf, (p - xf) * inv_f, (q - p) * inv_f);
        [du[0] - df[0], du[1] - df[1], du[2] - df[2], du[3] - df[3]]
    }

    /// Refills `out` with the pieces of r over the whole whisker chain and their ranges: the
    /// scale ([`Relative::scale`]) and the shape scan ([`Relative::sign_changes_in`]) then read
    /// each piece once instead of forming it again.
    pub fn pieces_into(&self, out: &mut Pieces) {
        let (w, f) = (self.whisker, self.wall);
        let Pieces { list, whisker, wall } = out;
        whisker.clear();
        whisker.extend((0..w.x.len().saturating_sub(1)).map(|i| w.segment(i)));
        wall.clear();
        wall.extend((0..f.x.len().saturating_sub(1)).map(|i| f.segment(i)));
        list.clear();
        let cached = Segments { whisker, wall };
        self.pieces(cached, w.x[0], w.x[w.x.len() - 1], |p, q, segments, d| {
            let (lo, hi) = cubic_range(&d);
            list.push(Piece { p, q, segments, d, lo, hi });
        });
    }

    /// [`r_scale`] from the pieces of [`Relative::pieces_into`].
    pub fn scale(&self, pieces: &Pieces) -> f64 {
        let (lo, hi) =
            pieces.list.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p.lo), h.max(p.hi)));
        self.whisker.u.iter().chain(&self.wall.u).fold(lo.abs().max(hi.abs()), |m, v| m.max(v.abs()))
    }

    /// Smallest and largest r (m) on [a, b] (a ≤ b, inside both chains).
    pub fn range(&self, a: f64, b: f64) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        self.pieces(Segments::default(), a, b, |_, _, _, d| {
            let (l, h) = cubic_range(&d);
            lo = lo.min(l);
            hi = hi.max(h);
        });
        (lo, hi)
    }

    /// Sign changes of r over the profile samples `xs` (from [`profile_depths_into`]) below
    /// `window_end`, ignoring samples with |r| ≤ `tol`: the count of [`sign_changes`] over
    /// the sampled profile. Pieces on which r stays beyond ±2 `tol` count as one sample of their
    /// sign (the rounding of their range is far below `tol`); the others are split (around
    /// their crossing, or in four) down to a few samples, which are then evaluated one by one.
    pub fn sign_changes(&self, xs: &[f64], window_end: f64, tol: f64) -> usize {
        let mut scan = self.count_scan(Segments::default(), xs, window_end, tol);
        let (x0, x1) = (xs[0], xs[xs.len() - 1]);
        self.pieces(Segments::default(), x0, window_end.min(x1), |p, q, _, d| scan.piece(p, q, &d, cubic_range(&d)));
        scan.changes()
    }

    /// As [`Relative::sign_changes`], from the pieces of [`Relative::pieces_into`] (the same
    /// count: the pieces before the window's end are the same, the last one is cut there). The
    /// samples must start where the whisker chain does, as [`profile_depths_into`]'s do.
    pub fn sign_changes_in(&self, pieces: &Pieces, xs: &[f64], window_end: f64, tol: f64) -> usize {
        let b = window_end.min(xs[xs.len() - 1]);
        if pieces.list.first().is_none_or(|p| p.p != xs[0]) {
            return self.sign_changes(xs, window_end, tol);
        }
        let cached = pieces.segments();
        let mut scan = self.count_scan(cached, xs, window_end, tol);
        for piece in &pieces.list {
            if piece.q >= b {
                let q = b.min(piece.q).max(piece.p);
                let d = self.piece(cached, piece.segments.0, piece.segments.1, piece.p, q);
                scan.piece(piece.p, q, &d, cubic_range(&d));
                break;
            }
            scan.piece(piece.p, piece.q, &piece.d, (piece.lo, piece.hi));
        }
        scan.changes()
    }

    /// A scan of the samples `xs` from the first, for `goal`, up to the last (callers narrow it),
    /// reading segments from `cached` where it holds them.
    fn scan<'s>(&'s self, cached: Segments<'s>, xs: &'s [f64], goal: Goal) -> SignScan<'s> {
        SignScan {
            relative: *self,
            cached,
            xs,
            k: 0,
            k_window: xs.len(),
            inv_dx: match xs {
                [first, .., last] if last > first => (xs.len() - 1) as f64 / (last - first),
                _ => 0.0,
            },
            goal,
            cursors: (Cursor::new(self.whisker, cached.whisker), Cursor::new(self.wall, cached.wall)),
        }
    }

    /// A shape scan of the samples `xs` below `window_end`, ignoring |r| ≤ `tol`.
    fn count_scan<'s>(&'s self, cached: Segments<'s>, xs: &'s [f64], window_end: f64, tol: f64) -> SignScan<'s> {
        let mut scan = self.scan(cached, xs, Goal::Count { tol, last: 0.0, changes: 0 });
        scan.k_window = count_below(xs, scan.inv_dx, |x| x < window_end, window_end, (0, xs.len()));
        scan
    }

    /// Whether every profile sample of `xs` in [a, b] (and r at a and b) satisfies `r > 0`
    /// (`positive`) or `r < 0`; samples are evaluated only when the range of r on [a, b] does
    /// not decide it. `scale` (m) bounds the rounding of r: |u| and |f| are at most about it.
    /// `xs` are increasing.
    pub fn one_sign(&self, a: f64, b: f64, xs: &[f64], positive: bool, scale: f64) -> bool {
        self.one_sign_given(Segments::default(), self.range(a, b), (a, b), xs, positive, scale)
    }

    /// As [`Relative::one_sign`], with the range of r on [a, b] from the pieces of
    /// [`Relative::pieces_into`] (the stored ranges of the pieces inside [a, b]).
    pub fn one_sign_in(&self, pieces: &Pieces, a: f64, b: f64, xs: &[f64], positive: bool, scale: f64) -> bool {
        // Bounds, not the range, on the two pieces [a, b] cuts: when they do not settle it, the
        // scan that follows forms the ranges it needs (the answer is the samples' either way).
        let bounds = self.bounds_in(pieces, a, b, loose_range);
        self.one_sign_given(pieces.segments(), bounds, (a, b), xs, positive, scale)
    }

    /// [`Relative::one_sign`] on [a, b] given bounds (lo, hi) of r there (m).
    fn one_sign_given(
        &self,
        cached: Segments<'_>,
        (lo, hi): (f64, f64),
        (a, b): (f64, f64),
        xs: &[f64],
        positive: bool,
        scale: f64,
    ) -> bool {
        let (lo, hi) = if positive { (lo, hi) } else { (-hi, -lo) };
        let margin = 1e-12 * scale;
        if lo > margin {
            return true;
        }
        if hi < -margin {
            return false;
        }
        let ok = |r: f64| if positive { r > 0.0 } else { r < 0.0 };
        let r_at =
            |x: f64| self.whisker.deflection(x).unwrap_or(f64::NAN) - self.wall.deflection(x).unwrap_or(f64::NAN);
        if !(ok(r_at(a)) && ok(r_at(b))) {
            return false;
        }
        // The samples are increasing: those in [a, b] are one run of them, scanned piece by
        // piece as the shape is (ranges first, samples only where r comes near zero).
        let mut scan = self.scan(cached, xs, Goal::OneSign { positive, margin, holds: true });
        let all = (0, xs.len());
        (scan.k, scan.k_window) =
            (count_below(xs, scan.inv_dx, |x| x < a, a, all), count_below(xs, scan.inv_dx, |x| x <= b, b, all));
        scan.k_window = scan.k_window.max(scan.k);
        self.pieces(cached, a, b, |p, q, _, d| scan.piece(p, q, &d, cubic_range(&d)));
        matches!(scan.goal, Goal::OneSign { holds: true, .. })
    }

    /// As [`Relative::range`], from the pieces of [`Relative::pieces_into`]: the pieces inside
    /// [a, b] are read, the two it cuts formed again (the same values: the same pieces). Only
    /// the tests read it: it checks the piece lookup of [`Relative::one_sign_in`].
    #[cfg(test)]
    fn range_in(&self, pieces: &Pieces, a: f64, b: f64) -> (f64, f64) {
        self.bounds_in(pieces, a, b, cubic_range)
    }

    /// Bounds of r on [a, b]: the stored ranges of the pieces inside, `cut` of the two it cuts.
    fn bounds_in(&self, pieces: &Pieces, a: f64, b: f64, cut: fn(&[f64; 4]) -> (f64, f64)) -> (f64, f64) {
        let list = &pieces.list;
        if list.is_empty() || a < list[0].p || b > list[list.len() - 1].q || a > b {
            return self.range(a, b);
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        // The piece holding a, as `pieces` finds it: the first that ends after a (or the last).
        let first = list.partition_point(|piece| piece.q <= a).min(list.len() - 1);
        for (k, piece) in list[first..].iter().enumerate() {
            let p = if k == 0 { a } else { piece.p };
            let q = b.min(piece.q).max(p);
            let (l, h) = if (p, q) == (piece.p, piece.q) {
                (piece.lo, piece.hi)
            } else {
                cut(&self.piece(pieces.segments(), piece.segments.0, piece.segments.1, p, q))
            };
            lo = lo.min(l);
            hi = hi.max(h);
            if q >= b {
                break;
            }
        }
        (lo, hi)
    }
}

/// The cubic pieces of r over a whisker chain, with their ranges ([`Relative::pieces_into`]);
/// a buffer a study reuses from point to point.
#[derive(Debug, Clone, Default)]
pub struct Pieces {
    list: Vec<Piece>,
    /// The segments of the whisker and the wall chain (formed once: the pieces cut by a window
    /// and the scans' cursors read them instead of forming them again).
    whisker: Vec<Segment>,
    wall: Vec<Segment>,
}

impl Pieces {
    fn segments(&self) -> Segments<'_> {
        Segments { whisker: &self.whisker, wall: &self.wall }
    }
}

/// One piece: r on [p, q] (m) in power form `d` on s ∈ [0, 1], from the whisker and wall
/// segments `segments`, with its smallest and largest value (m).
#[derive(Debug, Clone, Copy)]
struct Piece {
    p: f64,
    q: f64,
    segments: (usize, usize),
    d: [f64; 4],
    lo: f64,
    hi: f64,
}

/// What a [`SignScan`] establishes about the samples.
#[derive(Debug, Clone, Copy)]
enum Goal {
    /// Their sign changes ([`Relative::sign_changes`]), ignoring |r| ≤ tol: the last
    /// significant value seen and the count so far.
    Count { tol: f64, last: f64, changes: usize },
    /// Whether all are of one sign, r > 0 (`positive`) or r < 0 ([`Relative::one_sign`]);
    /// ranges beyond ±margin settle a piece.
    OneSign { positive: bool, margin: f64, holds: bool },
}

/// A scan of profile samples piece by piece: a piece whose range settles the goal counts as one
/// sample; the others are split (around their crossing, or in four) down to a few samples,
/// which are then evaluated.
struct SignScan<'c> {
    relative: Relative<'c>,
    /// The chains' segments, where formed once.
    cached: Segments<'c>,
    /// The sample depths.
    xs: &'c [f64],
    /// Next sample index.
    k: usize,
    /// First sample index past the scanned ones.
    k_window: usize,
    /// 1 / the sample spacing (1/m; 0 for fewer than two samples).
    inv_dx: f64,
    goal: Goal,
    cursors: (Cursor, Cursor),
}

/// Newton steps refining a crossing's secant estimate in [`SignScan::around_crossing`]: two
/// were faster than three (each waits on a division) and than one on fig6-fine's points.
const NEWTON_STEPS: usize = 2;

/// A piece with more samples than this that comes near zero is split; one with fewer has them
/// evaluated (a split costs about as much as evaluating this many samples).
const SPLIT_ABOVE: usize = 8;

impl SignScan<'_> {
    /// The first sample index from `self.k` with x > q, at most the window's end.
    fn first_sample_after(&self, q: f64) -> usize {
        count_below(self.xs, self.inv_dx, |x| x <= q, q, (self.k, self.k_window))
    }

    /// The sign changes counted (0 for a one-sign scan).
    fn changes(&self) -> usize {
        if let Goal::Count { changes, .. } = self.goal { changes } else { 0 }
    }

    /// Whether r within (lo, hi) on a piece settles it: beyond ±2 tol (a count), or beyond
    /// ±margin (one sign).
    fn settles(&self, lo: f64, hi: f64) -> bool {
        match self.goal {
            Goal::Count { tol, .. } => lo > 2.0 * tol || hi < -2.0 * tol,
            Goal::OneSign { margin, .. } => lo > margin || hi < -margin,
        }
    }

    /// Takes one value of r: a sample, or a settled piece's bound.
    fn take(&mut self, r: f64) {
        match &mut self.goal {
            Goal::Count { tol, last, changes } => {
                if r.abs() > *tol {
                    if *last != 0.0 && (r > 0.0) != (*last > 0.0) {
                        *changes += 1;
                    }
                    *last = r;
                }
            }
            Goal::OneSign { positive, holds, .. } => *holds &= if *positive { r > 0.0 } else { r < 0.0 },
        }
    }

    /// The piece (p, q] with r in power form `d` on it and bounds (lo, hi) of r there.
    fn piece(&mut self, p: f64, q: f64, d: &[f64; 4], (lo, hi): (f64, f64)) {
        if matches!(self.goal, Goal::OneSign { holds: false, .. }) {
            return; // already decided
        }
        let end = self.first_sample_after(q);
        if end <= self.k {
            return; // no sample on it
        }
        if self.settles(lo, hi) {
            // Settled beyond the tolerance: its bound counts as a sample of its sign.
            self.take(if lo > 0.0 { lo } else { hi });
        } else if end - self.k > SPLIT_ABOVE {
            // Any split gives the same answer (each part is scanned exactly); this one is the
            // fastest found: around the crossing, else in quarters.
            let around = self.around_crossing(p, q, d, end - self.k);
            let cuts: &[f64] = match &around {
                Some(cuts) => cuts,
                None => &[0.0, 0.25, 0.5, 0.75, 1.0],
            };
            for (m, w) in cuts.windows(2).enumerate() {
                let pm = p + (q - p) * w[0];
                let qm = if m + 2 == cuts.len() { q } else { p + (q - p) * w[1] };
                let dm = shifted(d, w[0], w[1] - w[0]);
                // A part is mostly settled by the cheap bound; its range is formed only when
                // that bound does not settle it.
                let (l, h) = loose_range(&dm);
                let range = if self.settles(l, h) { (l, h) } else { cubic_range(&dm) };
                self.piece(pm, qm, &dm, range);
            }
            return;
        } else {
            let Relative { whisker, wall } = self.relative;
            for k in self.k..end {
                let x = self.xs[k];
                let r =
                    self.cursors.0.at(whisker, self.cached.whisker, x) - self.cursors.1.at(wall, self.cached.wall, x);
                self.take(r);
            }
        }
        self.k = end;
    }

    /// Cuts (fractions of the piece (p, q], increasing from 0 to 1) closely around the one
    /// crossing of r on it, for a piece of `samples` samples whose r has opposite signs at its
    /// ends: the parts on either side, with the samples next to the crossing, are then settled
    /// by their ranges,
    /// where quarters would take a few levels of splits. `None`: no such crossing (or it lies
    /// next to an end), split in quarters instead.
    fn around_crossing(&self, p: f64, q: f64, d: &[f64; 4], samples: usize) -> Option<[f64; 4]> {
        let (v0, v1) = (d[0], d[0] + d[1] + d[2] + d[3]);
        // (False for NaN too.)
        let crossing = v0 * v1 < 0.0 && self.inv_dx > 0.0;
        if samples <= 2 * SPLIT_ABOVE || !crossing {
            return None;
        }
        // The secant's root, refined by Newton steps where they stay inside: only an
        // estimate (a poor one costs time, not correctness: the parts are scanned exactly).
        let mut s = v0 / (v0 - v1);
        for _ in 0..NEWTON_STEPS {
            let value = d[0] + s * (d[1] + s * (d[2] + s * d[3]));
            let slope = d[1] + s * (2.0 * d[2] + 3.0 * s * d[3]);
            let next = s - value / slope;
            if !(next > 0.0 && next < 1.0) {
                break;
            }
            s = next;
        }
        // A quarter of a sample spacing either side: the samples next to the crossing are then
        // settled by the outer parts' ranges (r is a quarter spacing's change away from zero at
        // the cuts), and at most one sample is evaluated. A missed root costs a split of the part
        // holding it, never the count. (Two and a half spacings, five samples evaluated, took
        // 4.5 % more instructions on a fig6 grid.)
        let half = 0.25 / (self.inv_dx * (q - p));
        let (a, b) = (s - half, s + half);
        (a > 0.0 && b < 1.0).then_some([0.0, a, b, 1.0])
    }
}

/// Bounds of the cubic d on s ∈ [0, 1], wider than [`cubic_range`]'s but without its square root
/// and divisions: |d1 s + d2 s² + d3 s³| ≤ |d1| + |d2| + |d3|.
fn loose_range(d: &[f64; 4]) -> (f64, f64) {
    let v = d[1].abs() + d[2].abs() + d[3].abs();
    (d[0] - v, d[0] + v)
}

/// Sampled profiles over the follicle, SI units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    /// Depth from the follicle base, in m.
    pub x: Vec<f64>,
    /// Absolute whisker displacement u(x), in m.
    pub u: Vec<f64>,
    /// Follicle-wall displacement f(x), in m.
    pub f: Vec<f64>,
    /// Relative displacement r(x) = u(x) − f(x), in m.
    pub r: Vec<f64>,
}

/// Everything reported about a solved follicle model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollicleResult {
    /// The follicle's name ("" for the model's main follicle).
    pub name: String,
    /// Depth of the ring sinus, in m.
    pub x_rs: f64,
    /// r at the ring sinus, in m (positive: opposite to the deflection direction).
    pub r_rs: f64,
    /// Shape class of r(x).
    pub shape: Shape,
    /// Number of sign changes of r on [0, 0.95 L).
    pub sign_changes: usize,
    /// Landmark depths, in m.
    pub landmarks: Vec<(String, f64)>,
    /// Sampled profiles.
    pub profile: Profile,
    /// In a Space model, r as the transverse vector it is (None in Line and Plane models).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transverse: Option<Transverse>,
}

/// r in a Space model: the whisker's displacement relative to the wall is a vector in the
/// plane across the whisker axis x. `r_rs` and `profile.r` of [`FollicleResult`] are its
/// component along the follicle's `direction` ψ; this is the rest.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Transverse {
    /// ψ, the angle of the signed direction (0, cos ψ, sin ψ) about x from +y, in rad.
    pub direction: f64,
    /// r at the RS across ψ, along (0, −sin ψ, cos ψ), in m (zero while the whisker stays in
    /// the plane of its deflection).
    pub r_rs_across: f64,
    /// |r| at the RS, in m.
    pub r_rs_magnitude: f64,
    /// The direction of r at the RS, in rad about x from +y toward +z, in (−π, π].
    pub r_rs_angle: f64,
    /// r(x) across ψ at the profile depths, in m.
    pub r_across: Vec<f64>,
}

impl Transverse {
    /// From the components along and across ψ at the RS and the across profile.
    // Not inlined, as `Along::angle`: inlined into a study's output loop, its `sin_cos` was
    // hoisted out of the loop and run at every point of a Plane study too (0.6 % of its time).
    #[inline(never)]
    pub fn new(direction: f64, r_rs_along: f64, r_rs_across: f64, r_across: Vec<f64>) -> Self {
        let (s, c) = direction.sin_cos();
        let (ry, rz) = (r_rs_along * c - r_rs_across * s, r_rs_along * s + r_rs_across * c);
        Self { direction, r_rs_across, r_rs_magnitude: ry.hypot(rz), r_rs_angle: rz.atan2(ry), r_across }
    }
}

/// The transverse direction a chain is read along.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Along {
    /// Line and Plane models: the y displacement Uy and its slope Rz.
    Y,
    /// Space: the unit vector (0, cos ψ, sin ψ), ψ in rad, as (sin ψ, cos ψ). Its deflection is
    /// Uy cos ψ + Uz sin ψ and its slope Rz cos ψ − Ry sin ψ (a rotation Ry tilts the axis toward
    /// −z).
    Angle(f64, f64),
}

impl Along {
    /// The direction at angle ψ (rad). Sine and cosine are taken here, once, and only for a
    /// Space model: with ψ inside the enum, the compiler hoisted `sin_cos` out of the node loop
    /// and ran it on the unset payload of `Y` too (a slow huge-argument reduction, 3.5 % of a
    /// Plane study's time). Not inlined: `sin_cos` may be executed speculatively, a call may not.
    #[inline(never)]
    fn angle(psi: f64) -> Self {
        let (s, c) = psi.sin_cos();
        Along::Angle(s, c)
    }
}

fn chain_into(
    model: &Model,
    solution: &Solution,
    nodes: &[NodeId],
    what: &str,
    along: Along,
    out: &mut Chain,
) -> Result<(), ModelError> {
    let map = model.dof_map();
    let d = &solution.solution.displacements;
    // Plain lookups in the loop (this runs at every study point); the error only when one fails.
    let get = |node: NodeId, kind: DofKind| map.index(Dof::new(node, kind)).map(|i| d[i]);
    let missing = |node: NodeId, kinds: &[DofKind]| {
        let kind = kinds.iter().copied().find(|&k| get(node, k).is_none()).unwrap_or(kinds[0]);
        ModelError::Invalid {
            path: model.path().into(),
            location: format!("follicle field {what}"),
            message: format!(
                "node \"{}\" has no {kind} DOF (no beam connects it); list only nodes of a beam chain",
                model.node_names()[node.0]
            ),
        }
    };
    out.x.clear();
    out.u.clear();
    out.theta.clear();
    for &n in nodes {
        out.x.push(solution.instance.node_x[n.0]);
        match along {
            Along::Y => {
                let (Some(u), Some(theta)) = (get(n, DofKind::Uy), get(n, DofKind::Rz)) else {
                    return Err(missing(n, &[DofKind::Uy, DofKind::Rz]));
                };
                out.u.push(u);
                out.theta.push(theta);
            }
            Along::Angle(s, c) => {
                let kinds = [DofKind::Uy, DofKind::Uz, DofKind::Rz, DofKind::Ry];
                let (Some(uy), Some(uz), Some(rz), Some(ry)) =
                    (get(n, kinds[0]), get(n, kinds[1]), get(n, kinds[2]), get(n, kinds[3]))
                else {
                    return Err(missing(n, &kinds));
                };
                out.u.push(uy * c + uz * s);
                out.theta.push(rz * c - ry * s);
            }
        }
    }
    check_increasing(model, what, out)
}

/// The error for a chain `what` whose nodes are not base first with strictly increasing x.
fn check_increasing(model: &Model, what: &str, chain: &Chain) -> Result<(), ModelError> {
    if chain.x.windows(2).any(|w| w[1] <= w[0]) {
        return Err(ModelError::Invalid {
            path: model.path().into(),
            location: format!("follicle field {what}"),
            message: "the nodes must be listed base first, with strictly increasing x".into(),
        });
    }
    Ok(())
}

/// Where the chains of a follicle read a solution of a Line or Plane model: per node, its
/// index and the equation indices of its Uy and Rz, found once (for a study, whose points
/// would otherwise look up every DOF again: most of the time of reading the chains by name).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainIndices {
    whisker: Vec<[usize; 3]>,
    wall: Vec<[usize; 3]>,
}

impl ChainIndices {
    /// For follicle `index` of [`follicles`]; None in a Space model, for a follicle the model
    /// lacks or a node without a Uy or Rz DOF ([`follicle_chains_into`] then reads the chains,
    /// or says what is wrong).
    pub fn try_new(model: &Model, index: usize) -> Option<Self> {
        let def = follicles(model).get(index).filter(|def| def.direction.is_none())?;
        let map = model.dof_map();
        let nodes = |nodes: &[NodeId]| -> Option<Vec<[usize; 3]>> {
            nodes
                .iter()
                .map(|&n| Some([n.0, map.index(Dof::new(n, DofKind::Uy))?, map.index(Dof::new(n, DofKind::Rz))?]))
                .collect()
        };
        Some(Self { whisker: nodes(&def.whisker)?, wall: nodes(&def.wall)? })
    }
}

/// [`follicle_chains_into`] for the follicle of `indices` (bit for bit the same chains and
/// errors).
pub fn follicle_chains_indexed_into(
    model: &Model,
    solution: &Solution,
    indices: &ChainIndices,
    whisker: &mut Chain,
    wall: &mut Chain,
) -> Result<(), ModelError> {
    let (x, d) = (&solution.instance.node_x, &solution.solution.displacements);
    for (what, nodes, out) in [("whisker", &indices.whisker, &mut *whisker), ("wall", &indices.wall, &mut *wall)] {
        // Sized once, then written in place: no capacity check per value.
        for buffer in [&mut out.x, &mut out.u, &mut out.theta] {
            buffer.resize(nodes.len(), 0.0);
        }
        let written = out.x.iter_mut().zip(out.u.iter_mut()).zip(out.theta.iter_mut());
        for (&[n, u, theta], ((x_out, u_out), theta_out)) in nodes.iter().zip(written) {
            (*x_out, *u_out, *theta_out) = (x[n], d[u], d[theta]);
        }
        check_increasing(model, what, out)?;
    }
    check_span(model, whisker, wall)
}

/// The angle ψ (rad) of follicle `index`'s signed direction in a Space model at parameter
/// `values`; None in Line and Plane models (r is along y).
pub fn follicle_direction(model: &Model, index: usize, values: &[f64]) -> Option<f64> {
    follicles(model).get(index)?.direction.as_ref().map(|e| e.eval(values))
}

/// Refills `whisker` and `wall` with the chains of follicle `index` of [`follicles`] in
/// `solution`, checking that the wall spans the whisker (no allocation once the buffers have
/// grown: a study calls this at every point). In a Space model the chains are the components
/// along the follicle's `direction` ψ.
pub fn follicle_chains_into(
    model: &Model,
    solution: &Solution,
    index: usize,
    whisker: &mut Chain,
    wall: &mut Chain,
) -> Result<(), ModelError> {
    let psi = follicle_direction(model, index, &solution.instance.parameters);
    chains_along(model, solution, index, psi.map_or(Along::Y, Along::angle), whisker, wall)
}

/// In a Space model, refills `whisker` and `wall` with the components of follicle `index`
/// across its `direction`, along (0, −sin ψ, cos ψ), and returns true; returns false (buffers
/// untouched) in Line and Plane models, where there is no such component.
pub fn follicle_cross_chains_into(
    model: &Model,
    solution: &Solution,
    index: usize,
    whisker: &mut Chain,
    wall: &mut Chain,
) -> Result<bool, ModelError> {
    let Some(psi) = follicle_direction(model, index, &solution.instance.parameters) else {
        return Ok(false);
    };
    chains_along(model, solution, index, Along::angle(psi + std::f64::consts::FRAC_PI_2), whisker, wall)?;
    Ok(true)
}

fn chains_along(
    model: &Model,
    solution: &Solution,
    index: usize,
    along: Along,
    whisker: &mut Chain,
    wall: &mut Chain,
) -> Result<(), ModelError> {
    let def = follicles(model).get(index).ok_or_else(|| ModelError::Invalid {
        path: model.path().into(),
        location: "follicle".into(),
        message:
            "the model has no `follicle` section, so r(x) is not defined; add one naming the whisker and wall nodes"
                .into(),
    })?;
    chain_into(model, solution, &def.whisker, "whisker", along, whisker)?;
    chain_into(model, solution, &def.wall, "wall", along, wall)?;
    check_span(model, whisker, wall)
}

/// The error for a wall chain that does not span the whisker chain.
fn check_span(model: &Model, whisker: &Chain, wall: &Chain) -> Result<(), ModelError> {
    let (x0, x1) = (whisker.x[0], whisker.x[whisker.x.len() - 1]);
    if wall.x[0] > x0 || wall.x[wall.x.len() - 1] < x1 {
        return Err(ModelError::Invalid {
            path: model.path().into(),
            location: "follicle field wall".into(),
            message: format!("the wall must span the whisker chain [{x0} m, {x1} m]"),
        });
    }
    Ok(())
}

/// The largest of |r| on the follicle and the nodal |u| and |f| (m): the scale of r's rounding.
/// Rounding noise of r = u − f is relative to u and f, not to r: a whisker that only follows its
/// wall (a neighbour in a row) has r at noise level and no shape.
pub fn r_scale(whisker: &Chain, wall: &Chain) -> f64 {
    let relative = Relative { whisker, wall };
    let mut pieces = Pieces::default();
    relative.pieces_into(&mut pieces);
    relative.scale(&pieces)
}

/// Sign changes of r at the profile samples on [0, [`SHAPE_WINDOW`] L) of the whisker chain,
/// ignoring magnitudes below 1e-9 of [`r_scale`] (rounding noise of a zero, not a side).
/// `xs` are the profile sample depths ([`profile_depths_into`]); `scale` is [`r_scale`].
pub fn shape_sign_changes(whisker: &Chain, wall: &Chain, xs: &[f64], scale: f64) -> usize {
    let relative = Relative { whisker, wall };
    let mut pieces = Pieces::default();
    relative.pieces_into(&mut pieces);
    shape_sign_changes_in(&relative, &pieces, xs, scale)
}

/// As [`shape_sign_changes`], from the pieces of [`Relative::pieces_into`].
pub fn shape_sign_changes_in(relative: &Relative<'_>, pieces: &Pieces, xs: &[f64], scale: f64) -> usize {
    let x = &relative.whisker.x;
    let (x0, x1) = (x[0], x[x.len() - 1]);
    let window_end = x0 + SHAPE_WINDOW * (x1 - x0);
    relative.sign_changes_in(pieces, xs, window_end, 1e-9 * scale)
}

impl FollicleResult {
    /// Post-processes a solution of a model that has a `follicle` section.
    pub fn try_new(model: &Model, solution: &Solution) -> Result<Self, ModelError> {
        Self::try_new_for(model, solution, 0)
    }

    /// Post-processes follicle `index` of [`follicles`].
    pub fn try_new_for(model: &Model, solution: &Solution, index: usize) -> Result<Self, ModelError> {
        let (mut whisker, mut wall) = (Chain::default(), Chain::default());
        follicle_chains_into(model, solution, index, &mut whisker, &mut wall)?;
        let def = &follicles(model)[index];
        let (x0, x1) = (whisker.x[0], whisker.x[whisker.x.len() - 1]);
        let (x_rs, landmarks) = follicle_depths(model, index, &solution.instance.parameters).expect("follicle present");
        let mut x = Vec::with_capacity(PROFILE_POINTS);
        profile_depths_into(x0, x1, &mut x);
        let u = whisker.sample(&x);
        let f = wall.sample(&x);
        let r = u.iter().zip(&f).map(|(u, f)| u - f).collect();
        let profile = Profile { x, u, f, r };
        let r_at = |x: f64| -> Option<f64> { Some(whisker.deflection(x)? - wall.deflection(x)?) };
        let r_rs = r_at(x_rs).ok_or_else(|| ModelError::Invalid {
            path: model.path().into(),
            location: "follicle field rs".into(),
            message: format!("the RS depth {x_rs} m lies outside the whisker chain [{x0} m, {x1} m]"),
        })?;
        let n = shape_sign_changes(&whisker, &wall, &profile.x, r_scale(&whisker, &wall));
        let transverse = transverse(model, solution, index, x_rs, &profile.x)?;
        Ok(Self {
            name: def.name.clone(),
            x_rs,
            r_rs,
            shape: Shape::from_sign_changes(n),
            sign_changes: n,
            landmarks,
            profile,
            transverse,
        })
    }
}

/// The [`Transverse`] part of a Space follicle's result (None in Line and Plane models).
fn transverse(
    model: &Model,
    solution: &Solution,
    index: usize,
    x_rs: f64,
    xs: &[f64],
) -> Result<Option<Transverse>, ModelError> {
    let (mut whisker, mut wall) = (Chain::default(), Chain::default());
    if !follicle_cross_chains_into(model, solution, index, &mut whisker, &mut wall)? {
        return Ok(None);
    }
    let (mut along_w, mut along_f) = (Chain::default(), Chain::default());
    follicle_chains_into(model, solution, index, &mut along_w, &mut along_f)?;
    let r_at = |w: &Chain, f: &Chain| w.deflection(x_rs).unwrap_or(f64::NAN) - f.deflection(x_rs).unwrap_or(f64::NAN);
    let across = whisker.sample(xs).iter().zip(wall.sample(xs)).map(|(u, f)| u - f).collect();
    let psi = follicle_direction(model, index, &solution.instance.parameters).expect("a Space follicle");
    Ok(Some(Transverse::new(psi, r_at(&along_w, &along_f), r_at(&whisker, &wall), across)))
}

/// The profile table: x, u, f, r in SI with units in the header (in a Space model also
/// `r_across_m`, r across the follicle's direction).
pub fn profile_csv(result: &FollicleResult) -> Vec<u8> {
    let p = &result.profile;
    match &result.transverse {
        None => fem_model::output::csv_bytes(
            &["x_m", "u_m", "f_m", "r_m"],
            (0..p.x.len()).map(|i| vec![p.x[i], p.u[i], p.f[i], p.r[i]]),
        ),
        Some(t) => fem_model::output::csv_bytes(
            &["x_m", "u_m", "f_m", "r_m", "r_across_m"],
            (0..p.x.len()).map(|i| vec![p.x[i], p.u[i], p.f[i], p.r[i], t.r_across[i]]),
        ),
    }
}

/// The r(x) figure: r in µm against depth in mm, landmarks marked.
pub fn profile_figure(model: &Model, f: &FollicleResult) -> LineFigure {
    let mm = |x: f64| x * 1e3;
    LineFigure {
        title: format!(
            "{}{}: relative displacement r(x) = u(x) − f(x), shape {}",
            model.name,
            if f.name.is_empty() { String::new() } else { format!(" ({})", f.name) },
            f.shape
        ),
        x_label: "depth from follicle base x (mm)".into(),
        y_label: "r (µm)".into(),
        series: vec![Series {
            label: format!("r(x); r(RS) = {:+.3} µm", f.r_rs * 1e6),
            x: f.profile.x.iter().map(|&x| mm(x)).collect(),
            y: f.profile.r.iter().map(|&r| r * 1e6).collect(),
            color: PALETTE[0],
            width: 3,
        }],
        markers: f.landmarks.iter().map(|(n, x)| (n.clone(), mm(*x))).collect(),
        zero_line: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_changes_ignore_noise_and_zeros() {
        assert_eq!(sign_changes([1.0, 2.0, 3.0], 0.0), 0);
        assert_eq!(sign_changes([1.0, -2.0, 3.0], 0.0), 2);
        assert_eq!(sign_changes([1.0, 0.0, 0.0, -1.0], 0.0), 1);
        assert_eq!(sign_changes([1.0, -1e-12, 1.0], 1e-9), 0);
    }

    #[test]
    fn chain_interpolates_a_cubic_exactly() {
        // u(x) = x³ − x has u' = 3x² − 1; cubic Hermite reproduces any cubic exactly.
        let xs = vec![0.0, 0.3, 1.0];
        let c = Chain {
            u: xs.iter().map(|x: &f64| x.powi(3) - x).collect(),
            theta: xs.iter().map(|x: &f64| 3.0 * x * x - 1.0).collect(),
            x: xs,
        };
        let xs = [0.0, 0.1, 0.3, 0.65, 1.0];
        for (x, sampled) in xs.iter().zip(c.sample(&xs)) {
            assert!((c.deflection(*x).unwrap() - (x * x * x - x)).abs() < 1e-15);
            assert!((sampled - (x * x * x - x)).abs() < 1e-15);
        }
        assert!(c.deflection(1.1).is_none());
    }

    use proptest::prelude::*;

    /// The sampled profile by the plain definition: every sample evaluated.
    fn sampled(w: &Chain, f: &Chain) -> (Vec<f64>, Vec<f64>) {
        let (x0, x1) = (w.x[0], w.x[w.x.len() - 1]);
        let mut x = Vec::new();
        profile_depths_into(x0, x1, &mut x);
        let r = w.sample(&x).iter().zip(f.sample(&x)).map(|(u, f)| u - f).collect();
        (x, r)
    }

    /// A whisker on the paper's node depths and a wall on other ones (so that pieces split at
    /// both), with nodal values from `v` (m and rad, scaled to a 1 mm follicle).
    fn chains(v: &[f64], wall_offset: f64) -> (Chain, Chain) {
        let wx = vec![0.0, 0.2e-3, 0.6e-3, 0.8e-3, 1.0e-3];
        let fx = vec![0.0, 0.35e-3 + wall_offset, 1.0e-3];
        let whisker = Chain {
            u: v[0..5].iter().map(|a| a * 1e-6).collect(),
            theta: v[5..10].iter().map(|a| a * 1e-2).collect(),
            x: wx,
        };
        let wall = Chain {
            u: v[10..13].iter().map(|a| a * 1e-6).collect(),
            theta: v[13..16].iter().map(|a| a * 1e-2).collect(),
            x: fx,
        };
        (whisker, wall)
    }

    proptest! {
        // A reader kept across chains and depths gives `Chain::deflection`'s bits at each call:
        // its kept shape is used only for the depth and node positions it was formed for (the
        // wall chain of `chains` moves a node with the offset, and depths repeat and change).
        #[test]
        fn a_depth_reader_reads_what_the_chain_reads(
            v in proptest::collection::vec(-1.0f64..1.0, 16),
            offsets in proptest::collection::vec(-0.1e-3f64..0.1e-3, 1..4),
            depths in proptest::collection::vec(-0.1e-3f64..1.1e-3, 1..6),
        ) {
            let mut reader = DepthReader::default();
            for &offset in &offsets {
                let (w, f) = chains(&v, offset);
                for &depth in depths.iter().chain(&depths) {
                    for chain in [&f, &w, &f] {
                        let (kept, direct) = (reader.deflection(chain, depth), chain.deflection(depth));
                        prop_assert_eq!(kept.map(f64::to_bits), direct.map(f64::to_bits), "depth {}", depth);
                    }
                }
            }
        }

        // Random piecewise cubics cross zero several times, at depths that fall anywhere between
        // samples: the shortcut must count exactly what the samples show.
        #[test]
        fn shortcut_sign_count_equals_the_sampled_count(
            v in proptest::collection::vec(-1.0f64..1.0, 16),
            offset in -0.1e-3f64..0.1e-3,
        ) {
            let (w, f) = chains(&v, offset);
            let (x, r) = sampled(&w, &f);
            let (x0, x1) = (x[0], x[x.len() - 1]);
            let window_end = x0 + SHAPE_WINDOW * (x1 - x0);
            let relative = Relative { whisker: &w, wall: &f };
            let mut pieces = Pieces::default();
            relative.pieces_into(&mut pieces);
            for tol in [0.0, 1e-9 * r_scale(&w, &f), 1e-2 * r_scale(&w, &f)] {
                let brute = sign_changes(x.iter().zip(&r).filter(|(x, _)| **x < window_end).map(|(_, r)| *r), tol);
                prop_assert_eq!(relative.sign_changes(&x, window_end, tol), brute);
                // From pieces formed once: the same count.
                prop_assert_eq!(relative.sign_changes_in(&pieces, &x, window_end, tol), brute);
            }
        }

        // The range bounds every value and is attained: compared with 20 001 dense samples, whose
        // extremes lie within (Δx)² |r''| / 8 ≈ 1e-10 of the true ones for these cubics.
        #[test]
        fn range_bounds_and_attains_the_extremes(
            v in proptest::collection::vec(-1.0f64..1.0, 16),
            ends in (0.0f64..1.0, 0.0f64..1.0),
        ) {
            let (w, f) = chains(&v, 0.0);
            let (a, b) = (ends.0.min(ends.1) * 1e-3, ends.0.max(ends.1) * 1e-3);
            let relative = Relative { whisker: &w, wall: &f };
            let (lo, hi) = relative.range(a, b);
            // From pieces formed once: the same pieces, so the same numbers, bit for bit.
            let mut pieces = Pieces::default();
            relative.pieces_into(&mut pieces);
            prop_assert_eq!(relative.range_in(&pieces, a, b), (lo, hi));
            let dense: Vec<f64> = (0..=20_000)
                .map(|k| a + (b - a) * k as f64 / 20_000.0)
                .map(|x| w.deflection(x).unwrap() - f.deflection(x).unwrap())
                .collect();
            let (dlo, dhi) = dense.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &r| (l.min(r), h.max(r)));
            let scale = r_scale(&w, &f);
            prop_assert!(lo <= dlo + 1e-12 * scale && hi >= dhi - 1e-12 * scale, "{lo} {hi} vs {dlo} {dhi}");
            prop_assert!(dlo - lo <= 1e-6 * scale && hi - dhi <= 1e-6 * scale, "{lo} {hi} vs {dlo} {dhi}");
        }

        #[test]
        fn one_sign_equals_the_sampled_check(
            v in proptest::collection::vec(-1.0f64..1.0, 16),
            ends in (0.0f64..1.0, 0.0f64..1.0),
            positive in any::<bool>(),
        ) {
            let (w, f) = chains(&v, 0.0);
            let (x, r) = sampled(&w, &f);
            let (a, b) = (ends.0.min(ends.1) * 1e-3, ends.0.max(ends.1) * 1e-3);
            let ok = |r: f64| if positive { r > 0.0 } else { r < 0.0 };
            let r_at = |x: f64| w.deflection(x).unwrap() - f.deflection(x).unwrap();
            let brute = ok(r_at(a)) && ok(r_at(b)) && x.iter().zip(&r).filter(|(x, _)| (a..=b).contains(*x)).all(|(_, r)| ok(*r));
            let relative = Relative { whisker: &w, wall: &f };
            let fast = relative.one_sign(a, b, &x, positive, r_scale(&w, &f));
            prop_assert_eq!(fast, brute);
            let mut pieces = Pieces::default();
            relative.pieces_into(&mut pieces);
            prop_assert_eq!(relative.one_sign_in(&pieces, a, b, &x, positive, r_scale(&w, &f)), brute);
        }
    }

    /// The counting from an estimate is the binary search's count for samples evenly spaced or
    /// not, for depths on samples, between them, outside them, infinite or NaN.
    #[test]
    fn counting_from_an_estimate_equals_the_binary_search() {
        let mut even = Vec::new();
        profile_depths_into(0.0, 1e-3, &mut even);
        let uneven: Vec<f64> = (0..200).map(|k| 1e-3 * (k as f64 / 199.0).powi(3)).collect();
        for xs in [&even[..], &uneven[..], &[0.5e-3][..], &[][..]] {
            let inv_dx = match xs {
                [first, .., last] if last > first => (xs.len() - 1) as f64 / (last - first),
                _ => 0.0,
            };
            let mut ats: Vec<f64> = xs.to_vec();
            ats.extend((0..=300).map(|k| -0.1e-3 + 1.2e-3 * k as f64 / 300.0));
            ats.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0, 1e-3 + 1e-19]);
            let n = xs.len();
            for at in ats {
                // The whole range, and narrower ones (a scan's remaining window).
                for (lo, hi) in [(0, n), (n / 3, n), (0, n / 2), (n / 4, n / 4), (n, n)] {
                    let bs = |pp: usize| pp.clamp(lo, hi);
                    let count = |below: &dyn Fn(f64) -> bool| count_below(xs, inv_dx, below, at, (lo, hi));
                    assert_eq!(count(&|x| x < at), bs(xs.partition_point(|&x| x < at)), "< {at} in {lo}..={hi}");
                    assert_eq!(count(&|x| x <= at), bs(xs.partition_point(|&x| x <= at)), "<= {at} in {lo}..={hi}");
                }
            }
        }
    }

    /// r ≡ 0 up to rounding (a whisker that follows its wall) has no sign change: noise below
    /// the tolerance is ignored by the shortcut as by the samples.
    #[test]
    fn a_wall_following_whisker_has_no_shape() {
        let v: Vec<f64> = (0..16).map(|i| ((i * 7919) % 13) as f64 / 13.0 - 0.5).collect();
        let (w, _) = chains(&v, 0.0);
        let mut f = w.clone();
        f.u.iter_mut().enumerate().for_each(|(i, u)| *u += if i % 2 == 0 { 1e-22 } else { -1e-22 });
        let (mut xs, scale) = (Vec::new(), r_scale(&w, &f));
        profile_depths_into(w.x[0], w.x[w.x.len() - 1], &mut xs);
        assert_eq!(shape_sign_changes(&w, &f, &xs, scale), 0);
    }
}
