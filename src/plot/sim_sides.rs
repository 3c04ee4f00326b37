//! The paper's Fig. 4 with its millimetres visible: each straight side of the base path in a
//! panel of its own, the deviation across the side drawn in millimetres against the distance
//! along it in metres (a thousandfold magnification of the error, stated on the axes). The
//! true base of every pass, the line fitted through it (precision), the planned path (zero:
//! the fitted line's distance from it is the accuracy) and the deposited nozzle's deviation
//! from its own planned path.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::PlotContext;
use super::figure::{
    AXIS, CAPTION, Drawn, Figure, LABEL, Medium, draw_legend, font, legend_line, polyline, thin,
    tick, titled,
};
use crate::simulate::SimOutcome;
use crate::simulate::metrics::{fit_line, straight_groups};

/// Sides drawn at most (the longest, in order of first appearance).
const MAX_SIDES: usize = 6;

/// One side's curves, in (along m, across mm).
struct Side {
    label: char,
    length: f64,
    passes: usize,
    /// One polyline per pass.
    truth: Vec<Vec<(f64, f64)>>,
    nozzle: Vec<Vec<(f64, f64)>>,
    /// The fitted line's two ends.
    fit: [(f64, f64); 2],
    e_max: f64,
    e_rms: f64,
}

/// The straight sides of the planned base path with the run's curves on them.
fn sides(outcome: &SimOutcome, min_len: f64) -> Vec<Side> {
    let s = &outcome.samples;
    let xy = |p: [f64; 3]| [p[0], p[1]];
    let planned: Vec<[f64; 2]> = s.iter().map(|q| xy(q.planned)).collect();
    let mut groups = straight_groups(&planned, min_len);
    let len = |runs: &[(usize, usize)]| {
        let (a, b) = runs[0];
        (planned[b][0] - planned[a][0]).hypot(planned[b][1] - planned[a][1])
    };
    // The longest sides, then back in order of first appearance.
    let mut order: Vec<usize> = (0..groups.len()).collect();
    order.sort_by(|&a, &b| {
        len(&groups[b].1)
            .total_cmp(&len(&groups[a].1))
            .then(a.cmp(&b))
    });
    order.truncate(MAX_SIDES);
    order.sort_unstable();
    let keep: Vec<_> = order
        .iter()
        .map(|&i| std::mem::take(&mut groups[i]))
        .collect();
    let mut out = Vec::new();
    for (n, (u, runs)) in keep.into_iter().enumerate() {
        let v = [-u[1], u[0]];
        let p0 = planned[runs[0].0];
        let to = |p: [f64; 2]| {
            let d = [p[0] - p0[0], p[1] - p0[1]];
            (d[0] * u[0] + d[1] * u[1], d[0] * v[0] + d[1] * v[1])
        };
        let (mut truth, mut nozzle, mut pts) = (Vec::new(), Vec::new(), Vec::new());
        let mut along = (f64::INFINITY, f64::NEG_INFINITY);
        for &(a, b) in &runs {
            let mut t = Vec::new();
            let mut z = Vec::new();
            for q in &s[a..=b] {
                let (al, across) = to(xy(q.truth));
                along = (along.0.min(al), along.1.max(al));
                t.push((al, across * 1e3));
                pts.push(xy(q.truth));
                let e = [
                    q.nozzle_deposited[0] - q.nozzle_planned[0],
                    q.nozzle_deposited[1] - q.nozzle_planned[1],
                ];
                z.push((al, (e[0] * v[0] + e[1] * v[1]) * 1e3));
            }
            truth.push(t);
            nozzle.push(z);
        }
        let swap = u[1].abs() > u[0].abs();
        let Some(f) = fit_line(&pts, swap) else {
            continue;
        };
        // Two points of the fitted line, one at each end of the side.
        let on_fit = |al: f64| {
            let w = [p0[0] + al * u[0], p0[1] + al * u[1]];
            let p = if swap {
                [f.a * w[1] + f.b, w[1]]
            } else {
                [w[0], f.a * w[0] + f.b]
            };
            let (a, c) = to(p);
            (a, c * 1e3)
        };
        out.push(Side {
            label: (b'A' + n as u8) as char,
            length: along.1 - along.0,
            passes: runs.len(),
            truth,
            nozzle,
            fit: [on_fit(along.0), on_fit(along.1)],
            e_max: f.e_max,
            e_rms: f.e_rms,
        });
    }
    out
}

/// The figure.
pub(super) struct SimSides<'a> {
    pub outcome: &'a SimOutcome,
    pub ctx: &'a PlotContext<'a>,
}

impl Figure for SimSides<'_> {
    fn size(&self) -> (u32, u32) {
        (1800, 1200)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        medium: Medium,
    ) -> Result<(), String> {
        let body = titled(
            root,
            &self.ctx.title(
                "each straight side of the base path: mm across against m along (errors ×1000)",
            ),
        )?;
        let sides = sides(self.outcome, self.ctx.robot.simulation.min_segment_length);
        if sides.is_empty() {
            body.draw(&Text::new(
                "no straight side of the base path is long enough to fit",
                (40, 40),
                font(CAPTION),
            ))
            .drawn()?;
            return Ok(());
        }
        let cols = if sides.len() > 1 { 2 } else { 1 };
        let rows = sides.len().div_ceil(cols);
        let panels = body.split_evenly((rows, cols));
        for (k, (side, area)) in sides.iter().zip(panels.iter()).enumerate() {
            draw_side(side, area, medium, k == 0)?;
        }
        Ok(())
    }
}

fn draw_side<DB: DrawingBackend>(
    side: &Side,
    area: &DrawingArea<DB, Shift>,
    medium: Medium,
    legend: bool,
) -> Result<(), String> {
    let all = side.truth.iter().chain(&side.nozzle).flatten();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let span = (y1 - y0).max(0.5);
    let (y0, y1) = (y0 - 0.1 * span, y1 + if legend { 0.7 } else { 0.15 } * span);
    let x1 = x1.max(x0 + 1e-3);
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "side {}: {:.2} m, {} passes; fit e_max {:.1} mm, e_rms {:.1} mm",
                side.label,
                side.length,
                side.passes,
                side.e_max * 1e3,
                side.e_rms * 1e3
            ),
            font(CAPTION),
        )
        .margin(10)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .drawn()?;
    chart
        .configure_mesh()
        .x_desc("along the side (m)")
        .y_desc("across (mm)")
        .x_label_formatter(&|v| tick(*v, x1 - x0))
        .y_label_formatter(&|v| tick(*v, y1 - y0))
        .axis_desc_style(font(AXIS))
        .label_style(font(LABEL))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .drawn()?;
    let (w, h) = chart.plotting_area().dim_in_pixel();
    let (sx, sy) = (w as f64 / (x1 - x0), h as f64 / (y1 - y0));
    let red = RGBColor(220, 30, 30);
    let blue = RGBColor(31, 119, 180);
    let green = RGBColor(0, 150, 60);
    let traces = [
        (
            &side.nozzle,
            BLACK,
            "nozzle as deposited, across its planned path",
        ),
        (&side.truth, blue, "base, true path"),
    ];
    for (lines, color, label) in traces {
        let elements: Vec<_> = lines
            .iter()
            .flat_map(|l| {
                polyline(
                    thin(l.iter().copied(), sx, sy),
                    color.stroke_width(1),
                    medium,
                )
            })
            .collect();
        let series = chart.draw_series(elements).drawn()?;
        if legend {
            series.label(label).legend(legend_line(color, 3));
        }
    }
    let plan = chart
        .draw_series(polyline(
            vec![(x0, 0.0), (x1, 0.0)],
            red.stroke_width(2),
            medium,
        ))
        .drawn()?;
    if legend {
        plan.label("base, planned path").legend(legend_line(red, 3));
    }
    let fit = chart
        .draw_series([DashedPathElement::new(
            side.fit,
            9,
            5,
            green.stroke_width(2),
        )])
        .drawn()?;
    if legend {
        fit.label("line fitted to the true base")
            .legend(move |(x, y)| {
                DashedPathElement::new([(x, y), (x + 22, y)], 7, 4, green.stroke_width(2))
            });
        draw_legend(&mut chart, false)?;
    }
    Ok(())
}
