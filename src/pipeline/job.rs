//! Stage 1: the print as its distinct contours, each turned for the base, and the layers that
//! place them. A drawing is the same contours on every layer; a slicer's layers may repeat a
//! contour or bring new ones: each distinct contour is blended, followed by the base and
//! named in messages once.

use thiserror::Error;

use crate::types::{Contour, Sliced};

/// The sliced path has no layer, or a layer without contours.
#[derive(Clone, Debug, PartialEq, Error)]
#[error("the sliced path has nothing to print: {reason}")]
pub struct EmptyPrint {
    /// What is missing.
    pub reason: String,
}

/// One contour on one layer, as the input lists it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Placed {
    /// Index of the (distinct) contour in [`Job::contours`].
    pub path: usize,
    /// The contour's index within its layer in the input: the trajectory's `contour` column.
    pub label: u32,
    /// Line of its file where it starts (0: none), for messages.
    pub line: usize,
}

/// One layer of the print, as the input lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Tip height, m.
    pub z: f64,
    /// The contours, in input order (the nozzle path picks the printing order).
    pub contours: Vec<Placed>,
    /// Whether its closed contours are printed clockwise: the other way round from how the
    /// job holds them, the base driving its ring backwards (to unwind the hose, see
    /// [`crate::pipeline::hose`]).
    pub reversed: bool,
}

/// A print in terms of its distinct contours: each oriented for the base, and the layers
/// that place them.
#[derive(Clone, Debug)]
pub struct Job {
    /// Distinct contours: closed ones counter-clockwise (the base runs outside).
    pub contours: Vec<Contour>,
    /// How each is named in messages.
    pub names: Vec<String>,
    /// The layers, bottom up, each placing some of the contours.
    pub layers: Vec<Layer>,
    /// The bead height of the collision model, m.
    pub layer_height: f64,
    /// For each contour, the stretch of a wall it is when a wall is printed in stretches from
    /// different sides (none: the contour is printed whole).
    pub stretches: Vec<Option<Stretch>>,
}

/// A stretch of an open wall printed on its own, from one side of the wall: the job's contour
/// is its polyline; the nozzle path takes it from the whole wall, so its leads at a cut follow
/// the wall and the stretches meet exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct Stretch {
    /// The whole wall, as the job held it.
    pub wall: Contour,
    /// Where the stretch begins along the wall blended at `corner_radius`, m.
    pub from: f64,
    /// Where it ends, m.
    pub to: f64,
    /// Whether it is printed against the wall's direction (the base on the wall's left).
    pub reversed: bool,
    /// The corner radius the arc lengths are measured with, m.
    pub corner_radius: f64,
}

impl Job {
    /// The lowest and highest layers' tip heights, m: the reach every base path must give.
    pub fn z_range(&self) -> (f64, f64) {
        self.layers
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), l| {
                (lo.min(l.z), hi.max(l.z))
            })
    }

    /// The distinct contours of `sliced` and where they go. A drawing's closed contours start
    /// in the middle of their longest side; a slicer's keep the slicer's seam.
    pub fn new(sliced: &Sliced, drawing: bool) -> Result<Job, EmptyPrint> {
        if sliced.layers.is_empty() {
            return Err(EmptyPrint {
                reason: "no layers".into(),
            });
        }
        let mut raw: Vec<&Contour> = Vec::new();
        let mut job = Job {
            contours: Vec::new(),
            names: Vec::new(),
            layers: Vec::new(),
            layer_height: sliced.layer_height(),
            stretches: Vec::new(),
        };
        for (k, layer) in sliced.layers.iter().enumerate() {
            if layer.contours.is_empty() {
                return Err(EmptyPrint {
                    reason: format!("layer {k} has no contour"),
                });
            }
            let mut placed = Vec::with_capacity(layer.contours.len());
            for (i, c) in layer.contours.iter().enumerate() {
                let path = match raw.iter().position(|r| *r == c) {
                    Some(p) => p,
                    None => {
                        raw.push(c);
                        job.contours.push(oriented(c, drawing));
                        job.stretches.push(None);
                        job.names.push(match layer.lines.get(i) {
                            Some(&line) if line > 0 => {
                                format!("contour {i} of layer {k} (line {line})")
                            }
                            _ if drawing => format!("contour {i}"),
                            _ => format!("contour {i} of layer {k}"),
                        });
                        raw.len() - 1
                    }
                };
                placed.push(Placed {
                    path,
                    label: i as u32,
                    line: layer.lines.get(i).copied().unwrap_or(0),
                });
            }
            job.layers.push(Layer {
                z: layer.z,
                contours: placed,
                reversed: false,
            });
        }
        Ok(job)
    }

    /// The same job with the closed contours of each layer `k` printed clockwise where
    /// `clockwise(k)`.
    pub fn with_directions(&self, clockwise: impl Fn(usize) -> bool) -> Job {
        let mut job = self.clone();
        for (k, layer) in job.layers.iter_mut().enumerate() {
            layer.reversed = clockwise(k);
        }
        job
    }

    /// The same job with open contour `i` drawn the other way.
    pub fn reversed(&self, i: usize) -> Job {
        let mut job = self.clone();
        job.contours[i].points.reverse();
        if let Some(s) = &mut job.stretches[i] {
            s.reversed = !s.reversed;
        }
        job
    }

    /// The same job with open contour `i` printed in `stretches` of it instead, each with its
    /// polyline (each placed wherever the wall is, named after it and where it lies along it).
    pub fn split(&self, i: usize, stretches: Vec<(Contour, Stretch)>) -> Job {
        let mut job = self.clone();
        let n = stretches.len();
        let name = &self.names[i];
        let pieces: Vec<(Contour, String, Option<Stretch>)> = stretches
            .into_iter()
            .enumerate()
            .map(|(k, (polyline, s))| {
                let label = format!(
                    "{name}, stretch {} of {n} ({:.3} to {:.3} m along it)",
                    k + 1,
                    s.from,
                    s.to
                );
                (polyline, label, Some(s))
            })
            .collect();
        let (mut contours, mut names, mut kept): (Vec<_>, Vec<_>, Vec<_>) = (
            job.contours.drain(..i).collect(),
            job.names.drain(..i).collect(),
            job.stretches.drain(..i).collect(),
        );
        for (c, l, s) in pieces {
            contours.push(c);
            names.push(l);
            kept.push(s);
        }
        contours.extend(job.contours.drain(1..));
        names.extend(job.names.drain(1..));
        kept.extend(job.stretches.drain(1..));
        (job.contours, job.names, job.stretches) = (contours, names, kept);
        for layer in &mut job.layers {
            let mut placed = Vec::with_capacity(layer.contours.len() + n);
            for p in &layer.contours {
                if p.path == i {
                    placed.extend((0..n).map(|k| Placed { path: i + k, ..*p }));
                } else if p.path > i {
                    placed.push(Placed {
                        path: p.path + n - 1,
                        ..*p
                    });
                } else {
                    placed.push(*p);
                }
            }
            layer.contours = placed;
        }
        job
    }
}

/// A contour turned for the base: counter-clockwise if closed, starting mid-side for a
/// drawing (a slicer's seam is kept, its point first).
fn oriented(c: &Contour, drawing: bool) -> Contour {
    let mut c = c.clone();
    if c.closed {
        if !c.is_ccw() {
            c.points.reverse();
            c.points.rotate_right(1);
        }
        if drawing {
            start_mid_longest_side(&mut c);
        }
    }
    c
}

/// Starts a closed contour in the middle of its longest side: the lead-in then brings the
/// nozzle and the base up to speed on a straight, where the base is abeam and not turning, and
/// the flow starts there, away from any corner.
fn start_mid_longest_side(contour: &mut Contour) {
    let n = contour.points.len();
    let side = |i: usize| (contour.points[(i + 1) % n] - contour.points[i]).norm();
    let Some(i) = (0..n).max_by(|&a, &b| side(a).total_cmp(&side(b))) else {
        return;
    };
    let mid = nalgebra::center(&contour.points[i], &contour.points[(i + 1) % n]);
    contour.points.rotate_left((i + 1) % n);
    contour.points.insert(0, mid);
}
