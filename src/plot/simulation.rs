//! Pictures of a simulated execution, as in the paper's Fig. 4: the true base path against the
//! planned one across every pass with the lines fitted through each straight stretch, the
//! deposited nozzle trace, the markers; and the deposition error along the contour per layer.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::figure::{
    AXIS, CAPTION, Drawn, Figure, LABEL, Medium, PALETTE, draw_legend, font, legend_line, polyline,
    thin, tick, titled, write_figure,
};
use super::top_view::{extent, world_chart};
use super::{PlotContext, PlotError};
use crate::simulate::{Marker, SimOutcome, SimSample};

/// File stems of the simulation figures, in the order they are written.
pub const SIM_FIGURES: [&str; 3] = ["sim-paths", "sim-sides", "sim-deposition"];

/// Writes the simulation figures into `dir` (created if missing) as SVG and PNG; returns the
/// files. `ctx` names the specimen and robot; `markers` is the layout the run used.
pub fn write_simulation_plots(
    outcome: &SimOutcome,
    markers: &[Marker],
    ctx: &PlotContext,
    dir: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(dir).map_err(|source| crate::types::OutputError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files = write_figure(
        dir,
        SIM_FIGURES[0],
        &SimPaths {
            outcome,
            markers,
            ctx,
        },
    )?;
    files.extend(write_figure(
        dir,
        SIM_FIGURES[1],
        &super::sim_sides::SimSides { outcome, ctx },
    )?);
    files.extend(write_figure(
        dir,
        SIM_FIGURES[2],
        &Deposition { outcome, ctx },
    )?);
    Ok(files)
}

/// The pass a sample belongs to: its lap when the simulation repeated a layer, else its layer.
fn pass(outcome: &SimOutcome, s: &SimSample) -> u32 {
    if outcome.metrics.laps > 1 {
        s.lap
    } else {
        s.layer
    }
}

/// The samples split into passes (contiguous runs of one pass number).
fn passes(outcome: &SimOutcome) -> Vec<(u32, &[SimSample])> {
    let mut out = Vec::new();
    let s = &outcome.samples;
    let mut start = 0;
    for k in 1..=s.len() {
        if k == s.len() || pass(outcome, &s[k]) != pass(outcome, &s[start]) {
            out.push((pass(outcome, &s[start]), &s[start..k]));
            start = k;
        }
    }
    out
}

/// True against planned paths, fitted lines, markers.
struct SimPaths<'a> {
    outcome: &'a SimOutcome,
    markers: &'a [Marker],
    ctx: &'a PlotContext<'a>,
}

impl Figure for SimPaths<'_> {
    fn size(&self) -> (u32, u32) {
        (1800, 1100)
    }

    /// The figure panel by panel, top to bottom; each panel is a few plotters calls on the
    /// areas the layout split, which is why it is long.
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        medium: Medium,
    ) -> Result<(), String> {
        let m = &self.outcome.metrics;
        let laps = if m.laps > 1 {
            format!("{} laps", m.laps)
        } else {
            "every layer".into()
        };
        let body = titled(
            root,
            &self.ctx.title(&format!("simulated execution, {laps}")),
        )?;
        let samples = self.outcome.samples.iter();
        let bounds = extent(
            samples
                .clone()
                .flat_map(|s| [s.truth, s.planned, s.nozzle_deposited])
                .map(|p| (p[0], p[1]))
                .chain(self.markers.iter().map(|mk| (mk.x, mk.y))),
        );
        let (mut chart, scale) = world_chart(&body, bounds)?;
        // The plan first, so the true path (millimetres off it) is drawn over it.
        let red = RGBColor(220, 30, 30);
        chart
            .draw_series(polyline(
                thin(
                    self.outcome
                        .samples
                        .iter()
                        .map(|s| (s.planned[0], s.planned[1])),
                    scale,
                    scale,
                ),
                red.stroke_width(2),
                medium,
            ))
            .drawn()?
            .label(match m.precision.accuracy {
                Some(a) => format!(
                    "base, planned path: {:.1} mm from the fits (accuracy)",
                    a * 1e3
                ),
                None => "base, planned path (no straight stretch: accuracy not measured)".into(),
            })
            .legend(legend_line(red, 3));
        let passes = passes(self.outcome);
        // One element list per pass: plotters fills each bitmap line on its own.
        let traces = [
            ("nozzle as deposited", BLACK, 1u32),
            ("base, true path", RGBColor(31, 119, 180), 1),
        ];
        for (k, (label, color, width)) in traces.into_iter().enumerate() {
            let mut elements = Vec::new();
            for (_, run) in &passes {
                let pts = run.iter().map(|s| {
                    if k == 0 {
                        (s.nozzle_deposited[0], s.nozzle_deposited[1])
                    } else {
                        (s.truth[0], s.truth[1])
                    }
                });
                elements.extend(polyline(
                    thin(pts, scale, scale),
                    color.stroke_width(width),
                    medium,
                ));
            }
            chart
                .draw_series(elements)
                .drawn()?
                .label(format!("{label}, {} passes", passes.len()))
                .legend(legend_line(color, 3));
        }
        let green = RGBColor(0, 150, 60);
        let fits: Vec<_> = m
            .precision
            .segments
            .iter()
            .map(|seg| {
                let f = &seg.fit;
                let (u0, u1) = if f.swapped {
                    (seg.start[1], seg.end[1])
                } else {
                    (seg.start[0], seg.end[0])
                };
                let at = |u: f64| {
                    let v = f.a * u + f.b;
                    if f.swapped { (v, u) } else { (u, v) }
                };
                DashedPathElement::new([at(u0), at(u1)], 9, 5, green.stroke_width(2))
            })
            .collect();
        // Fits exist exactly where the precision was measured.
        if let (false, Some(e_max), Some(e_rms)) =
            (fits.is_empty(), m.precision.e_max, m.precision.e_rms)
        {
            chart
                .draw_series(fits)
                .drawn()?
                .label(format!(
                    "lines fitted to the true base: {:.1} mm max, {:.1} mm rms",
                    e_max * 1e3,
                    e_rms * 1e3
                ))
                .legend(|(x, y)| {
                    DashedPathElement::new(
                        [(x, y), (x + 22, y)],
                        7,
                        4,
                        RGBColor(0, 150, 60).stroke_width(2),
                    )
                });
        }
        if !self.markers.is_empty() {
            let purple = RGBColor(120, 40, 160);
            chart
                .draw_series(self.markers.iter().map(|mk| {
                    Rectangle::new(
                        [(mk.x - 0.04, mk.y - 0.04), (mk.x + 0.04, mk.y + 0.04)],
                        purple.filled(),
                    )
                }))
                .drawn()?
                .label(format!("fiducial markers ({})", self.markers.len()))
                .legend(move |(x, y)| {
                    Rectangle::new([(x + 5, y - 6), (x + 17, y + 6)], purple.filled())
                });
        }
        draw_legend(&mut chart, true)?;
        Ok(())
    }
}

/// Deposition error along the contour, one line per pass.
struct Deposition<'a> {
    outcome: &'a SimOutcome,
    ctx: &'a PlotContext<'a>,
}

impl Figure for Deposition<'_> {
    fn size(&self) -> (u32, u32) {
        (1600, 900)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        medium: Medium,
    ) -> Result<(), String> {
        let m = &self.outcome.metrics;
        let body = titled(
            root,
            &self.ctx.title("simulated deposition error per layer"),
        )?;
        // Distance along the planned nozzle path within each pass, extruding samples only.
        let mut lines = Vec::new();
        for (p, run) in passes(self.outcome) {
            let mut along = 0.0;
            let mut prev: Option<&SimSample> = None;
            let mut pts = Vec::new();
            for s in run.iter().filter(|s| s.extruding) {
                if let Some(q) = prev {
                    along += (s.nozzle_planned[0] - q.nozzle_planned[0])
                        .hypot(s.nozzle_planned[1] - q.nozzle_planned[1]);
                }
                let e = (s.nozzle_deposited[0] - s.nozzle_planned[0])
                    .hypot(s.nozzle_deposited[1] - s.nozzle_planned[1]);
                pts.push((along, e * 1e3));
                prev = Some(s);
            }
            if !pts.is_empty() {
                lines.push((p, pts));
            }
        }
        let s_max = lines
            .iter()
            .filter_map(|(_, pts)| pts.last().map(|p| p.0))
            .fold(1e-3, f64::max);
        let e_max = lines
            .iter()
            .flat_map(|(_, pts)| pts.iter().map(|p| p.1))
            .fold(0.0, f64::max);
        let threshold = m.collapse_threshold * 1e3;
        let y1 = (e_max * 1.3).max(1e-3);
        let word = if m.laps > 1 { "lap" } else { "layer" };
        let mut chart = ChartBuilder::on(&body)
            .caption(
                format!(
                    "horizontal distance deposited − planned nozzle; largest offset between \
                     consecutive {word}s {:.1} mm at t = {:.1} s (collapse risk beyond {threshold:.0} mm)",
                    m.nozzle.layer_offset_max * 1e3,
                    m.nozzle.layer_offset_at
                ),
                font(CAPTION),
            )
            .margin(12)
            .margin_right(24)
            .x_label_area_size(52)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..s_max, 0.0..y1)
            .drawn()?;
        let (w, h) = chart.plotting_area().dim_in_pixel();
        let (sx, sy) = (w as f64 / s_max, h as f64 / y1);
        chart
            .configure_mesh()
            .x_desc("distance along the contour in the pass (m)")
            .y_desc("deposition error (mm)")
            .x_label_formatter(&|v| tick(*v, s_max))
            .y_label_formatter(&|v| tick(*v, y1))
            .axis_desc_style(font(AXIS))
            .label_style(font(LABEL))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(200, 200, 200))
            .draw()
            .drawn()?;
        for (k, (p, pts)) in lines.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let worst = pts.iter().map(|q| q.1).fold(0.0, f64::max);
            chart
                .draw_series(polyline(
                    thin(pts.iter().copied(), sx, sy),
                    color.stroke_width(2),
                    medium,
                ))
                .drawn()?
                .label(format!("{word} {p}: max {worst:.1} mm"))
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(3))
                });
        }
        draw_legend(&mut chart, false)?;
        Ok(())
    }
}
