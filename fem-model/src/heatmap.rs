//! Heat maps z(x, y) on a regular grid, rendered to SVG and PNG with the embedded font, with a
//! diverging blue–white–red colour scale symmetric about zero and a labelled colour bar.

use plotters::prelude::*;
use plotters::style::RGBColor;

use crate::plot::{FONT, Figure, ValueAxis};

/// A heat map of `z[i][j]` at (`x[i]`, `y[j]`), all in display units.
#[derive(Debug, Clone)]
pub struct HeatMap {
    /// Title above the plot.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Colour-bar label with unit.
    pub z_label: String,
    /// Cell centres along x (increasing).
    pub x: Vec<f64>,
    /// Cell centres along y (increasing).
    pub y: Vec<f64>,
    /// Values, `z[i][j]` at (`x[i]`, `y[j]`).
    pub z: Vec<Vec<f64>>,
    /// Feasibility of each cell, `feasible[i][j]`; the feasible region's boundary is drawn as a
    /// thick black line (empty: no outline).
    pub feasible: Vec<Vec<bool>>,
    /// Whether the x axis is logarithmic (cell edges then at geometric midpoints).
    pub log_x: bool,
    /// Whether the y axis is logarithmic.
    pub log_y: bool,
}

/// The boundary of the feasible cells: segments between a feasible cell and an infeasible one
/// or the plot's edge, with cell edges `xe` and `ye`.
pub fn outline(feasible: &[Vec<bool>], xe: &[f64], ye: &[f64]) -> Vec<[(f64, f64); 2]> {
    let at = |i: isize, j: isize| {
        i >= 0 && j >= 0 && feasible.get(i as usize).and_then(|c| c.get(j as usize)).copied().unwrap_or(false)
    };
    let mut segments = Vec::new();
    for (i, col) in feasible.iter().enumerate() {
        for (j, _) in col.iter().enumerate() {
            let (ii, jj) = (i as isize, j as isize);
            if !at(ii, jj) {
                continue;
            }
            let (x0, x1, y0, y1) = (xe[i], xe[i + 1], ye[j], ye[j + 1]);
            if !at(ii - 1, jj) {
                segments.push([(x0, y0), (x0, y1)]);
            }
            if !at(ii + 1, jj) {
                segments.push([(x1, y0), (x1, y1)]);
            }
            if !at(ii, jj - 1) {
                segments.push([(x0, y0), (x1, y0)]);
            }
            if !at(ii, jj + 1) {
                segments.push([(x0, y1), (x1, y1)]);
            }
        }
    }
    segments
}

/// The diverging colour of `v` ∈ [−1, 1]: blue (−1), white (0), red (+1).
fn diverging(v: f64) -> RGBColor {
    let v = v.clamp(-1.0, 1.0);
    let (blue, red) = ((33.0, 102.0, 172.0), (178.0, 24.0, 43.0));
    let (target, s) = if v < 0.0 { (blue, -v) } else { (red, v) };
    let mix = |c: f64| (255.0 + (c - 255.0) * s).round() as u8;
    RGBColor(mix(target.0), mix(target.1), mix(target.2))
}

/// Cell edges around centres `c`: midpoints, or geometric midpoints on a log axis.
fn edges_on(c: &[f64], log: bool) -> Vec<f64> {
    if log && c.iter().all(|v| *v > 0.0) {
        let logs: Vec<f64> = c.iter().map(|v| v.ln()).collect();
        return edges(&logs).into_iter().map(f64::exp).collect();
    }
    edges(c)
}

fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    if n == 1 {
        return vec![c[0] - 0.5, c[0] + 0.5];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(c[0] - 0.5 * (c[1] - c[0]));
    for w in c.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
    e
}

impl Figure for HeatMap {
    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let (w, _) = root.dim_in_pixel();
        let (main, bar) = root.split_horizontally(w.saturating_sub(130));
        let xe = edges_on(&self.x, self.log_x);
        let ye = edges_on(&self.y, self.log_y);
        let xa = ValueAxis { lo: xe[0], hi: xe[xe.len() - 1], log: self.log_x && xe[0] > 0.0 };
        let ya = ValueAxis { lo: ye[0], hi: ye[ye.len() - 1], log: self.log_y && ye[0] > 0.0 };
        let peak = self.z.iter().flatten().filter(|v| v.is_finite()).fold(0.0_f64, |m, v| m.max(v.abs()));
        let scale = if peak > 0.0 { peak } else { 1.0 };
        let mut chart = ChartBuilder::on(&main)
            .caption(&self.title, (FONT, 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(xa, ya)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .axis_desc_style((FONT, 18))
            .label_style((FONT, 15))
            .x_label_formatter(&|v| xa.label(*v))
            .y_label_formatter(&|v| ya.label(*v))
            .draw()?;
        chart.draw_series(self.z.iter().enumerate().flat_map(|(i, col)| {
            let (xe, ye) = (&xe, &ye);
            col.iter().enumerate().map(move |(j, &v)| {
                Rectangle::new([(xe[i], ye[j]), (xe[i + 1], ye[j + 1])], diverging(v / scale).filled())
            })
        }))?;
        if self.feasible.len() == self.x.len() {
            let black = ShapeStyle { color: BLACK.to_rgba(), filled: false, stroke_width: 3 };
            chart.draw_series(
                outline(&self.feasible, &xe, &ye).into_iter().map(|s| PathElement::new(s.to_vec(), black)),
            )?;
        }
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(60)
            .margin_bottom(64)
            .margin_right(8)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..1.0, -scale..scale)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(&self.z_label)
            .axis_desc_style((FONT, 16))
            .label_style((FONT, 14))
            .y_label_formatter(&crate::plot::tick_label)
            .draw()?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let a = -scale + 2.0 * scale * k as f64 / steps as f64;
            let b = -scale + 2.0 * scale * (k + 1) as f64 / steps as f64;
            Rectangle::new([(0.0, a), (1.0, b)], diverging(0.5 * (a + b) / scale).filled())
        }))?;
        root.present()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_and_edges() {
        assert_eq!(diverging(0.0), RGBColor(255, 255, 255));
        assert_eq!(diverging(1.0), RGBColor(178, 24, 43));
        assert_eq!(diverging(-2.0), RGBColor(33, 102, 172));
        assert_eq!(edges(&[0.0, 1.0, 3.0]), vec![-0.5, 0.5, 2.0, 4.0]);
    }

    #[test]
    fn the_outline_of_a_feasible_block_is_its_perimeter() {
        // A 2×2 feasible block in a 3×3 grid of unit cells: 8 unit segments, perimeter 8.
        let f = vec![vec![true, true, false], vec![true, true, false], vec![false, false, false]];
        let e = [0.0, 1.0, 2.0, 3.0];
        let s = outline(&f, &e, &e);
        assert_eq!(s.len(), 8);
        let length: f64 = s.iter().map(|[a, b]| (a.0 - b.0).abs() + (a.1 - b.1).abs()).sum();
        assert_eq!(length, 8.0);
        // Every segment lies on the block's boundary x = 0, x = 2, y = 0 or y = 2.
        assert!(s.iter().all(|[a, b]| [a, b].iter().all(|p| p.0 == 0.0 || p.0 == 2.0 || p.1 == 0.0 || p.1 == 2.0)));
        assert!(outline(&[vec![false]], &[0.0, 1.0], &[0.0, 1.0]).is_empty());
    }
}
