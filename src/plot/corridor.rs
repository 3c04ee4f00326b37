//! The searched base path's corridor, from above: the drawing, the search's stations along
//! each contour coloured by what binds there, every base position a lattice state puts the
//! base centre at (cells coloured by the best binding among them), the lattice path and the
//! smoothed base path where there is one, and where the search breaks (the stretch without a
//! way past, and a ring at the nozzle where it begins, as the error names it). It is the
//! candidate that passed, or the one whose failure got furthest: where that failure is a
//! sample's (a check, the start), a cross at the nozzle the error names.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::{
    Drawn, Figure, LABEL, Medium, draw_legend, font, legend_line, polyline, thin, titled,
};
use super::top_view::{extent, world_chart};
use crate::pipeline::base_path::corridor::{Binding, CorridorSurvey};
use crate::plan::SearchFailure;
use crate::types::Contour;

/// Colour of the break: the stretch without a way past and the ring where it begins.
pub const BREAK: RGBColor = RGBColor(200, 0, 160);

/// Radius of the ring at the break's start, px.
pub const BREAK_RING: u32 = 12;

/// Half the size of the cross where a sample of the candidate failed, px.
pub const FAILURE_CROSS: i32 = 14;

/// Cell and station colours by binding.
fn colour(b: Binding) -> RGBColor {
    match b {
        Binding::Admissible => RGBColor(40, 160, 60),
        Binding::Footprint => RGBColor(245, 150, 30),
        Binding::Reach => RGBColor(150, 150, 150),
    }
}

/// What each binding means, for the legend.
fn meaning(b: Binding, keep: f64) -> String {
    match b {
        Binding::Admissible => format!("admissible: reached, footprint {keep:.3} m clear"),
        Binding::Footprint => format!("reached, but the footprint within {keep:.3} m of a wall"),
        Binding::Reach => "not reached by the arm".into(),
    }
}

/// The corridor figure.
pub(super) struct CorridorView<'a> {
    /// The corridor.
    pub survey: &'a CorridorSurvey,
    /// The drawing.
    pub contours: &'a [Contour],
    /// The figure's title.
    pub title: String,
    /// The surveyed candidate's failure, on a refused plan.
    pub failure: Option<&'a SearchFailure>,
}

impl CorridorView<'_> {
    /// Bounds of everything drawn, m.
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let cell = self.survey.cell;
        let cells = self.survey.cells.iter().map(|(p, _)| p);
        extent(
            cells
                .clone()
                .map(|p| (p.x, p.y))
                .chain(cells.map(|p| (p.x + cell, p.y + cell)))
                .chain(
                    self.contours
                        .iter()
                        .flat_map(|c| &c.points)
                        .map(|p| (p.x, p.y)),
                )
                .chain(
                    self.survey
                        .pieces
                        .iter()
                        .flat_map(|p| &p.stations)
                        .map(|s| (s.nozzle.x, s.nozzle.y)),
                ),
        )
    }

    /// The errors of the breaks, and of a failed sample, each as lines of at most `width`
    /// characters.
    fn notes(&self, width: usize) -> Vec<String> {
        let mut lines = Vec::new();
        for b in self.survey.pieces.iter().filter_map(|p| p.broken.as_ref()) {
            wrap(&b.error.to_string(), width, &mut lines);
        }
        let Some(f) = self.failure else {
            return lines;
        };
        let ring = "the ring's is the one reported";
        let note = match (&f.at, f.reported) {
            (Some(_), true) => format!("candidate {} fails: {}", f.candidate, f.message),
            (Some(_), false) => format!(
                "candidate {} fails: {} (the search's furthest failure; {ring})",
                f.candidate, f.message
            ),
            // The break above is the failure.
            (None, true) => return lines,
            (None, false) => format!(
                "the search's furthest failure, candidate {}; {ring}",
                f.candidate
            ),
        };
        wrap(&note, width, &mut lines);
        lines
    }
}

/// A cross of half size `d` px about its anchor, in the break's colour.
fn cross(d: i32) -> [PathElement<(i32, i32)>; 2] {
    let pen = BREAK.stroke_width(4);
    [
        PathElement::new(vec![(-d, -d), (d, d)], pen),
        PathElement::new(vec![(-d, d), (d, -d)], pen),
    ]
}

/// `text` as lines of at most `width` characters (a longer word on a line of its own),
/// pushed onto `lines`.
fn wrap(text: &str, width: usize, lines: &mut Vec<String>) {
    let mut line = String::new();
    for word in text.split(' ') {
        if !line.is_empty() && line.len() + word.len() + 1 > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    lines.push(line);
}

impl Figure for CorridorView<'_> {
    fn size(&self) -> (u32, u32) {
        (1800, 1100 + 22 * self.notes(150).len() as u32)
    }

    // Long: the figure's layers one after the other, in drawing order (cells, specimen,
    // stations, paths, breaks, notes), each on the chart's long generic type.
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        medium: Medium,
    ) -> Result<(), String> {
        let body = titled(root, &self.title)?;
        let notes = self.notes(150);
        let (_, h) = body.dim_in_pixel();
        let (body, below) = body.split_vertically(h - 22 * notes.len() as u32);
        for (k, line) in notes.iter().enumerate() {
            below
                .draw_text(line, &font(LABEL).color(&BREAK), (90, 22 * k as i32))
                .drawn()?;
        }
        let (mut chart, scale) = world_chart(&body, self.bounds())?;
        let (survey, cell) = (self.survey, self.survey.cell);
        for binding in [Binding::Reach, Binding::Footprint, Binding::Admissible] {
            let c = colour(binding);
            let cells: Vec<_> = survey
                .cells
                .iter()
                .filter(|e| e.1 == binding)
                .map(|(p, _)| {
                    Rectangle::new([(p.x, p.y), (p.x + cell, p.y + cell)], c.mix(0.3).filled())
                })
                .collect();
            if cells.is_empty() {
                continue;
            }
            chart
                .draw_series(cells)
                .drawn()?
                .label(format!(
                    "base centre cells ({:.0} cm), {}",
                    cell * 100.0,
                    meaning(binding, survey.keep)
                ))
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 20, y + 6)], c.mix(0.4).filled())
                });
        }
        let bead = RGBColor(90, 90, 90);
        for (i, c) in self.contours.iter().enumerate() {
            let mut pts: Vec<(f64, f64)> = c.points.iter().map(|p| (p.x, p.y)).collect();
            if c.closed {
                pts.push(pts[0]);
            }
            let series = chart
                .draw_series(polyline(
                    thin(pts, scale, scale),
                    bead.stroke_width(2),
                    medium,
                ))
                .drawn()?;
            if i == 0 {
                series.label("specimen").legend(legend_line(bead, 2));
            }
        }
        for binding in [Binding::Admissible, Binding::Footprint, Binding::Reach] {
            let c = colour(binding);
            let dots: Vec<_> = survey
                .pieces
                .iter()
                .flat_map(|p| &p.stations)
                .filter(|s| s.binding == binding)
                .map(|s| Circle::new((s.nozzle.x, s.nozzle.y), 3, c.filled()))
                .collect();
            if dots.is_empty() {
                continue;
            }
            chart
                .draw_series(dots)
                .drawn()?
                .label(format!(
                    "station: best pose {}",
                    meaning(binding, survey.keep)
                ))
                .legend(move |(x, y)| Circle::new((x + 11, y), 4, c.filled()));
        }
        let blue = RGBColor(40, 60, 200);
        let cyan = RGBColor(0, 170, 200);
        // Each path's label once, on its first piece drawn.
        let mut labelled = [false; 2];
        for piece in &survey.pieces {
            let paths = [
                (&piece.lattice_path, blue, 1, "lattice path (base centre)"),
                (&piece.path, cyan, 3, "smoothed base path found"),
            ];
            for (k, (poses, colour, width, label)) in paths.into_iter().enumerate() {
                if poses.is_empty() {
                    continue;
                }
                let points = poses.iter().map(|p| (p.x, p.y));
                let series = chart
                    .draw_series(polyline(
                        thin(points, scale, scale),
                        colour.stroke_width(width),
                        medium,
                    ))
                    .drawn()?;
                if !std::mem::replace(&mut labelled[k], true) {
                    series.label(label).legend(legend_line(colour, width));
                }
            }
        }
        for (k, b) in survey
            .pieces
            .iter()
            .filter_map(|p| p.broken.as_ref())
            .enumerate()
        {
            let stretch: Vec<(f64, f64)> = b.stretch.iter().map(|p| (p.x, p.y)).collect();
            let start = stretch[0];
            chart
                .draw_series(polyline(stretch, BREAK.mix(0.7).stroke_width(9), medium))
                .drawn()?;
            let series = chart
                .draw_series([Circle::new(start, BREAK_RING, BREAK.stroke_width(3))])
                .drawn()?;
            if k == 0 {
                series
                    .label("where the search breaks (the error below)")
                    .legend(|(x, y)| Circle::new((x + 11, y), 7, BREAK.stroke_width(3)));
            }
        }
        if let Some((f, at)) = self.failure.and_then(|f| Some((f, f.at.as_ref()?))) {
            let [a, b] = cross(FAILURE_CROSS);
            chart
                .draw_series([EmptyElement::at((at.x, at.y)) + a + b])
                .drawn()?
                .label(format!(
                    "where candidate {} fails (the error below)",
                    f.candidate
                ))
                .legend(|(x, y)| {
                    let [a, b] = cross(7);
                    EmptyElement::at((x + 11, y)) + a + b
                });
        }
        draw_legend(&mut chart, true)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::base_path::BasePathError;
    use crate::pipeline::base_path::corridor::{SurveyBreak, SurveyPiece};
    use crate::types::Location;
    use nalgebra::Point2;

    /// A corridor of one piece, broken or not.
    fn survey(broken: bool) -> CorridorSurvey {
        let error = BasePathError::NoCandidate { strategy: "search" };
        CorridorSurvey {
            pieces: vec![SurveyPiece {
                name: "contour 0".into(),
                stations: Vec::new(),
                lattice_path: Vec::new(),
                path: Vec::new(),
                broken: broken.then(|| SurveyBreak {
                    error,
                    stretch: vec![Point2::new(0.0, 0.0)],
                }),
            }],
            cell: 0.05,
            cells: Vec::new(),
            keep: 0.1,
        }
    }

    fn notes(survey: &CorridorSurvey, failure: Option<&SearchFailure>) -> String {
        let view = CorridorView {
            survey,
            contours: &[],
            title: String::new(),
            failure,
        };
        view.notes(60).join("\n")
    }

    #[test]
    fn the_notes_say_whose_failure_is_drawn() {
        let at = Location {
            t: 1.5,
            sample: 30,
            layer: 0,
            along: 0.2,
            x: 1.0,
            y: 2.0,
            joint: None,
            during: None,
        };
        let failed = |at: Option<Location>, reported| SearchFailure {
            candidate: 7,
            message: "a check failed".into(),
            at,
            reported,
        };
        let (broken, whole) = (survey(true), survey(false));
        let proposed = "the search strategy proposed no base path";
        // A break is its own note; the failure it is adds nothing.
        assert_eq!(notes(&broken, None), proposed);
        assert_eq!(notes(&broken, Some(&failed(None, true))), proposed);
        let beside = notes(&broken, Some(&failed(None, false)));
        assert!(beside.starts_with(proposed), "{beside}");
        assert!(beside.contains("candidate 7; the ring's"), "{beside}");
        // A failed sample: its error, and whose it is, wrapped within the width.
        let sample = notes(&whole, Some(&failed(Some(at.clone()), true)));
        assert_eq!(sample, "candidate 7 fails: a check failed");
        let sample = notes(&whole, Some(&failed(Some(at), false)));
        assert!(sample.lines().all(|l| l.len() <= 60), "{sample}");
        assert!(
            sample
                .replace('\n', " ")
                .ends_with("the ring's is the one reported)")
        );
    }
}
