//! The top view, as in the paper's Fig. 3: specimen, nozzle path (red), base path (cyan), the
//! base footprint at regular intervals, the dashed synchronisation line at the start, where
//! each margin is worst, and the fiducial markers. Metric axes with equal aspect.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::PlotContext;
use super::figure::{
    Drawn, Figure, Medium, PALETTE, draw_legend, equal_aspect, legend_line, polyline, thin, titled,
    world_mesh,
};
use super::record::Recording;

/// The chart builder of a plan view (the top view, the simulated paths).
pub(super) fn builder<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
) -> ChartBuilder<'a, 'b, DB> {
    let mut b = ChartBuilder::on(area);
    b.margin(16)
        .margin_right(24)
        .x_label_area_size(52)
        .y_label_area_size(80);
    b
}

/// The chart of a plan view over `bounds` (x0, x1, y0, y1, m), equal scale on both axes with
/// room for the legend, its mesh drawn; also returns the scale, px/m.
pub(super) fn world_chart<'a, DB: DrawingBackend>(
    body: &'a DrawingArea<DB, Shift>,
    bounds: (f64, f64, f64, f64),
) -> Result<(WorldChart<'a, DB>, f64), String> {
    // Measure the plotting area first, then widen one axis range to match it.
    let (w, h) = builder(body)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)
        .drawn()?
        .plotting_area()
        .dim_in_pixel();
    let (xr, yr, scale) = equal_aspect((w, h), bounds, LEGEND_WIDTH);
    let mut chart = builder(body)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .drawn()?;
    world_mesh(&mut chart, xr, yr)?;
    Ok((chart, scale))
}

/// A plan view's chart, world metres on both axes.
pub(super) type WorldChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The smallest box (x0, x1, y0, y1) holding `points`; a unit box about the origin when there
/// are none.
pub(super) fn extent(points: impl IntoIterator<Item = (f64, f64)>) -> (f64, f64, f64, f64) {
    let b = points.into_iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |b, (x, y)| (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y)),
    );
    if b.0.is_finite() {
        b
    } else {
        (-1.0, 1.0, -1.0, 1.0)
    }
}

/// The top view figure.
pub(super) struct TopView<'a> {
    /// What was recorded.
    pub rec: &'a Recording,
    /// Names, robot, specimen and worst places.
    pub ctx: &'a PlotContext<'a>,
}

/// Space kept right of the drawing for the legend, px.
pub(super) const LEGEND_WIDTH: f64 = 470.0;

impl TopView<'_> {
    /// Corners of the base footprint at `pose`, closed.
    fn footprint(&self, pose: &crate::kinematics::BasePose) -> Vec<(f64, f64)> {
        let (hl, hw) = (
            0.5 * self.ctx.robot.base.length,
            0.5 * self.ctx.robot.base.width,
        );
        let (s, c) = pose.theta.sin_cos();
        [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw), (hl, hw)]
            .into_iter()
            .map(|(x, y)| (pose.x + c * x - s * y, pose.y + s * x + c * y))
            .collect()
    }

    /// Bounds of everything drawn, m.
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let path = self.rec.path.iter();
        extent(
            path.clone()
                .map(|p| (p.nozzle.x, p.nozzle.y))
                .chain(path.map(|p| (p.base.x, p.base.y)))
                .chain(self.rec.footprints.iter().flat_map(|f| self.footprint(f)))
                .chain(
                    self.ctx
                        .contours
                        .iter()
                        .flat_map(|c| &c.points)
                        .map(|p| (p.x, p.y)),
                )
                .chain(self.ctx.markers.iter().map(|m| (m.x, m.y))),
        )
    }
}

impl Figure for TopView<'_> {
    fn size(&self) -> (u32, u32) {
        (1800, 1100)
    }

    // Long: the figure's layers one after the other, in drawing order (footprints, specimen,
    // nozzle, base, start, markers, worst margins); apart, each would take the chart's long
    // generic type and the same scale, and say nothing more.
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        medium: Medium,
    ) -> Result<(), String> {
        let body = titled(root, &self.ctx.title("top view"))?;
        let (mut chart, scale) = world_chart(&body, self.bounds())?;

        // Footprints first, so the paths are drawn over them.
        let grey = RGBColor(110, 110, 140);
        let footprints: Vec<_> = self
            .rec
            .footprints
            .iter()
            .map(|f| PathElement::new(self.footprint(f), grey.mix(0.8).stroke_width(1)))
            .collect();
        if !footprints.is_empty() {
            chart
                .draw_series(footprints)
                .drawn()?
                .label(format!(
                    "base footprint {:.3} × {:.3} m, every {:.2} m of layer 0",
                    self.ctx.robot.base.length,
                    self.ctx.robot.base.width,
                    self.ctx.robot.base.length
                ))
                .legend(legend_line(grey, 2));
        }
        for (i, c) in self.ctx.contours.iter().enumerate() {
            let mut pts: Vec<(f64, f64)> = c.points.iter().map(|p| (p.x, p.y)).collect();
            if c.closed {
                pts.push(pts[0]);
            }
            let bead = RGBColor(200, 200, 200);
            // Drawn at the bead's width, to scale.
            let bead_width = self.ctx.robot.process.bead_width;
            let px = ((bead_width * scale).round() as u32).max(3);
            let series = chart
                .draw_series(polyline(pts, bead.stroke_width(px), medium))
                .drawn()?;
            if i == 0 {
                series
                    .label(format!(
                        "specimen, {:.0} mm bead to scale",
                        bead_width * 1e3
                    ))
                    .legend(legend_line(bead, px.min(12)));
            }
        }
        // The whole nozzle path pale (leads, travel moves), the extruding runs over it in red.
        let pale = RGBColor(240, 150, 150);
        chart
            .draw_series(polyline(
                thin(
                    self.rec.path.iter().map(|p| (p.nozzle.x, p.nozzle.y)),
                    scale,
                    scale,
                ),
                pale.stroke_width(2),
                medium,
            ))
            .drawn()?
            .label("nozzle, flow off (leads, travel)")
            .legend(legend_line(pale, 2));
        let red = RGBColor(220, 30, 30);
        let runs = self.rec.path.chunk_by(|a, b| a.extruding == b.extruding);
        for (i, run) in runs.filter(|r| r[0].extruding).enumerate() {
            let series = chart
                .draw_series(polyline(
                    thin(run.iter().map(|p| (p.nozzle.x, p.nozzle.y)), scale, scale),
                    red.stroke_width(3),
                    medium,
                ))
                .drawn()?;
            if i == 0 {
                series
                    .label("nozzle path, extruding")
                    .legend(legend_line(red, 3));
            }
        }
        let cyan = RGBColor(0, 170, 200);
        chart
            .draw_series(polyline(
                thin(
                    self.rec.path.iter().map(|p| (p.base.x, p.base.y)),
                    scale,
                    scale,
                ),
                cyan.stroke_width(3),
                medium,
            ))
            .drawn()?
            .label("base path (base_link centre)")
            .legend(legend_line(cyan, 3));
        let first = &self.rec.first;
        chart
            .draw_series(DashedLineSeries::new(
                [
                    (first.nozzle.x, first.nozzle.y),
                    (first.base.x, first.base.y),
                ],
                10,
                6,
                BLACK.stroke_width(2),
            ))
            .drawn()?
            .label("synchronisation at the start")
            .legend(|(x, y)| {
                plotters::element::DashedPathElement::new(
                    [(x, y), (x + 22, y)],
                    7,
                    4,
                    BLACK.stroke_width(2),
                )
            });
        chart
            .draw_series([
                Circle::new((first.nozzle.x, first.nozzle.y), 6, BLACK.filled()),
                Circle::new((first.base.x, first.base.y), 6, BLACK.filled()),
            ])
            .drawn()?
            .label(format!("start of printing (t = {:.1} s)", first.t))
            .legend(|(x, y)| Circle::new((x + 11, y), 5, BLACK.filled()));
        if !self.ctx.markers.is_empty() {
            let purple = RGBColor(120, 40, 160);
            chart
                .draw_series(self.ctx.markers.iter().map(|m| {
                    Rectangle::new(
                        [(m.x - 0.04, m.y - 0.04), (m.x + 0.04, m.y + 0.04)],
                        purple.filled(),
                    )
                }))
                .drawn()?
                .label("fiducial markers")
                .legend(move |(x, y)| {
                    Rectangle::new([(x + 5, y - 6), (x + 17, y + 6)], purple.filled())
                });
        }
        // Triangles in ten colours, then crosses: more than ten margins stay distinct.
        for (k, w) in self.ctx.worst.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let label = format!("worst {}", w.label);
            if k < PALETTE.len() {
                chart
                    .draw_series([TriangleMarker::new((w.x, w.y), 11, color.filled())])
                    .drawn()?
                    .label(label)
                    .legend(move |(x, y)| TriangleMarker::new((x + 11, y), 8, color.filled()));
            } else {
                chart
                    .draw_series([Cross::new((w.x, w.y), 9, color.stroke_width(3))])
                    .drawn()?
                    .label(label)
                    .legend(move |(x, y)| Cross::new((x + 11, y), 6, color.stroke_width(3)));
            }
        }
        draw_legend(&mut chart, true)?;
        Ok(())
    }
}
