//! The floor the print and the base stand on (`--floor`): a regular grid of heights,
//! bilinear between its points, never extrapolated.
//!
//! Two things follow from it. The nozzle: the first layer is laid one layer height above the
//! floor under the nozzle, and each later layer takes less of the floor's shape
//! ([`Levelling`]), so the print levels out toward a flat top. The base: it stands on the
//! floor under its footprint, its height and tilt those of the plane fitted to the floor under
//! the footprint's four corners ([`Floor::stance`]).

mod read;

pub use read::{parse_floor, read_floor};

use nalgebra::{Point2, Vector2};
use serde::Serialize;
use thiserror::Error;

use crate::input::ReadError;
use crate::kinematics::{BasePose, Stance};

/// Heights on a regular grid, world metres.
#[derive(Clone, Debug, PartialEq)]
pub struct Floor {
    /// The file it came from, for messages.
    pub file: String,
    x0: f64,
    dx: f64,
    nx: usize,
    y0: f64,
    dy: f64,
    ny: usize,
    /// Row-major by y: `z[j * nx + i]` at `(x0 + i·dx, y0 + j·dy)`.
    z: Vec<f64>,
}

/// Why a floor cannot be read or does not serve.
#[derive(Debug, Error)]
pub enum FloorError {
    /// The file cannot be read.
    #[error("floor {file}: {source}")]
    Read {
        /// The file.
        file: String,
        /// Why.
        source: ReadError,
    },
    /// A line does not follow the format.
    #[error("floor {file} line {line}: {message}")]
    Format {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Two points on one node.
    #[error("floor {file}: line {line} repeats the point x = {x}, y = {y}, first on line {first}")]
    Duplicate {
        /// The file.
        file: String,
        /// The repeat's line.
        line: usize,
        /// The first one's line.
        first: usize,
        /// World x, m.
        x: f64,
        /// World y, m.
        y: f64,
    },
    /// The points are not a regular grid.
    #[error("floor {file}: not a regular grid: {message}")]
    Irregular {
        /// The file.
        file: String,
        /// What is missing or uneven.
        message: String,
    },
    /// Fewer than 2 × 2 points.
    #[error("floor {file}: a grid needs at least 2 × 2 points, found {nx} × {ny}")]
    TooSmall {
        /// The file.
        file: String,
        /// Distinct x values.
        nx: usize,
        /// Distinct y values.
        ny: usize,
    },
    /// The print or the base goes where the grid says nothing.
    #[error(
        "floor {file} does not cover {what} at ({x:.3}, {y:.3}) m: the grid spans x {x0:.3}..{x1:.3}, \
         y {y0:.3}..{y1:.3} m"
    )]
    Outside {
        /// The file.
        file: String,
        /// What needs the floor there (the nozzle, a corner of the base), and when.
        what: String,
        /// World x, m.
        x: f64,
        /// World y, m.
        y: f64,
        /// The grid's extent.
        x0: f64,
        /// The grid's extent.
        x1: f64,
        /// The grid's extent.
        y0: f64,
        /// The grid's extent.
        y1: f64,
    },
    /// The floor under the base tilts beyond the robot file's limit.
    #[error(
        "the floor tilts {tilt_deg:.d$}° under the base at ({x:.3}, {y:.3}) m {what}, beyond the \
         robot's limit of {limit_deg:.d$}° (base.max_floor_tilt)",
        d = crate::types::digits::apart(*tilt_deg, &[*limit_deg], 2)
    )]
    TooSteep {
        /// The tilt of the fitted plane, degrees.
        tilt_deg: f64,
        /// The limit, degrees.
        limit_deg: f64,
        /// The base centre, world m.
        x: f64,
        /// The base centre, world m.
        y: f64,
        /// When (time, layer).
        what: String,
    },
}

impl Floor {
    /// The height at `(x, y)`, bilinear within the grid; `None` outside it.
    #[inline]
    pub fn height(&self, x: f64, y: f64) -> Option<f64> {
        let (u, v) = ((x - self.x0) / self.dx, (y - self.y0) / self.dy);
        let (umax, vmax) = ((self.nx - 1) as f64, (self.ny - 1) as f64);
        // A few nanometres of rounding at the edge are on the grid.
        const EDGE: f64 = 1e-9;
        if !(u >= -EDGE && u <= umax + EDGE && v >= -EDGE && v <= vmax + EDGE) {
            return None;
        }
        let (u, v) = (u.clamp(0.0, umax), v.clamp(0.0, vmax));
        let i = (u.floor() as usize).min(self.nx - 2);
        let j = (v.floor() as usize).min(self.ny - 2);
        let (fx, fy) = (u - i as f64, v - j as f64);
        let at = |i: usize, j: usize| self.z[j * self.nx + i];
        let bottom = at(i, j) + (at(i + 1, j) - at(i, j)) * fx;
        let top = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * fx;
        Some(bottom + (top - bottom) * fy)
    }

    /// The floor's steepest slope, a bound on how fast its height changes along any path
    /// (m per m): within a bilinear cell each partial derivative is linear across the cell,
    /// so it is largest at an edge of it, and the clamped floor off the grid is flat.
    pub fn max_slope(&self) -> f64 {
        let at = |i: usize, j: usize| self.z[j * self.nx + i];
        let mut steepest = 0.0f64;
        for j in 0..self.ny - 1 {
            for i in 0..self.nx - 1 {
                let gx = ((at(i + 1, j) - at(i, j)).abs())
                    .max((at(i + 1, j + 1) - at(i, j + 1)).abs())
                    / self.dx;
                let gy = ((at(i, j + 1) - at(i, j)).abs())
                    .max((at(i + 1, j + 1) - at(i + 1, j)).abs())
                    / self.dy;
                steepest = steepest.max(gx.hypot(gy));
            }
        }
        steepest
    }

    /// The height at `(x, y)`, or the error naming `what` needs it there.
    pub fn height_for(
        &self,
        x: f64,
        y: f64,
        what: impl FnOnce() -> String,
    ) -> Result<f64, FloorError> {
        self.height(x, y).ok_or_else(|| FloorError::Outside {
            file: self.file.clone(),
            what: what(),
            x,
            y,
            x0: self.x0,
            x1: self.x0 + (self.nx - 1) as f64 * self.dx,
            y0: self.y0,
            y1: self.y0 + (self.ny - 1) as f64 * self.dy,
        })
    }

    /// The height at the nearest point of the grid: for the timeline, which must give every
    /// instant a value; the plan refuses every sample whose nozzle is off the grid.
    #[inline]
    pub fn height_clamped(&self, x: f64, y: f64) -> f64 {
        let x1 = self.x0 + (self.nx - 1) as f64 * self.dx;
        let y1 = self.y0 + (self.ny - 1) as f64 * self.dy;
        self.height(x.clamp(self.x0, x1), y.clamp(self.y0, y1))
            .unwrap_or(0.0)
    }

    /// The most the floor rises above the plane `z = p[0] + p[1]·x + p[2]·y` under the
    /// rectangle `lo..hi`: over the nodes of every cell the rectangle touches (a bilinear cell
    /// less a plane is bilinear, highest at a node), or over the whole grid where the
    /// rectangle is off it. What a body's box, measured from the plane, must clear.
    pub fn highest_above(&self, lo: Vector2<f64>, hi: Vector2<f64>, p: [f64; 3]) -> f64 {
        let node = |i: usize, j: usize| {
            let (x, y) = (self.x0 + i as f64 * self.dx, self.y0 + j as f64 * self.dy);
            self.z[j * self.nx + i] - (p[0] + p[1] * x + p[2] * y)
        };
        let (ua, ub) = ((lo.x - self.x0) / self.dx, (hi.x - self.x0) / self.dx);
        let (va, vb) = ((lo.y - self.y0) / self.dy, (hi.y - self.y0) / self.dy);
        let (umax, vmax) = ((self.nx - 1) as f64, (self.ny - 1) as f64);
        let (i0, i1, j0, j1) =
            if ub < 0.0 || vb < 0.0 || ua > umax || va > vmax || !(ua <= ub && va <= vb) {
                (0, self.nx - 1, 0, self.ny - 1)
            } else {
                let low = |v: f64, n: usize| (v.floor().max(0.0) as usize).min(n - 1);
                let high = |v: f64, n: usize| (v.ceil().max(0.0) as usize).min(n - 1);
                (
                    low(ua, self.nx),
                    high(ub, self.nx),
                    low(va, self.ny),
                    high(vb, self.ny),
                )
            };
        let mut top = f64::NEG_INFINITY;
        for j in j0..=j1 {
            for i in i0..=i1 {
                top = top.max(node(i, j));
            }
        }
        top
    }

    /// Where the base stands at `pose` with a footprint `length` × `width`: the plane fitted
    /// by least squares to the floor under the footprint's four corners. The corners are
    /// symmetric about the base centre, so the fit is closed-form: the plane's height at the
    /// centre is the corners' mean, its slopes along base x and y the corners' differences.
    /// Roll and pitch are the rotations about base x and y (`Rz(θ)·Ry(pitch)·Rx(roll)`) that
    /// turn base z onto the plane's normal. `what` says when, for an error off the grid.
    pub fn stance(
        &self,
        pose: &BasePose,
        length: f64,
        width: f64,
        what: &dyn Fn() -> String,
    ) -> Result<Stance, FloorError> {
        let mut h = [0.0; 4];
        for (k, (p, name)) in corners(pose, length, width).into_iter().enumerate() {
            h[k] = self.height_for(p.x, p.y, || format!("the base's {name} corner {}", what()))?;
        }
        Ok(fit(h, length, width))
    }

    /// [`Floor::stance`] with the floor's nearest points where a corner is off the grid.
    pub fn stance_clamped(&self, pose: &BasePose, length: f64, width: f64) -> Stance {
        let h = corners(pose, length, width).map(|(p, _)| self.height_clamped(p.x, p.y));
        fit(h, length, width)
    }

    /// Grid points along x and y, and their spacing, m.
    pub fn shape(&self) -> ([usize; 2], [f64; 2]) {
        ([self.nx, self.ny], [self.dx, self.dy])
    }
}

/// The footprint's corners in the world: front left, front right, rear left, rear right.
fn corners(pose: &BasePose, length: f64, width: f64) -> [(Vector2<f64>, &'static str); 4] {
    let (a, b) = (0.5 * length, 0.5 * width);
    [
        (a, b, "front left"),
        (a, -b, "front right"),
        (-a, b, "rear left"),
        (-a, -b, "rear right"),
    ]
    .map(|(u, v, name)| (pose.transform_point(&Vector2::new(u, v)), name))
}

/// The plane fitted to the heights `h` of [`corners`]: its height at the centre is their mean,
/// its slopes their differences over the footprint's length and width.
fn fit(h: [f64; 4], length: f64, width: f64) -> Stance {
    let z = 0.25 * (h[0] + h[1] + h[2] + h[3]);
    let slope_x = (h[0] + h[1] - h[2] - h[3]) / (2.0 * length);
    let slope_y = (h[0] + h[2] - h[1] - h[3]) / (2.0 * width);
    Stance::from_slopes(z, slope_x, slope_y)
}

/// How the layers level out over the floor: the nozzle's height is
/// `z + top + w·(floor(x, y) − top)`, `z` the height it has over a flat floor and `w` the floor's
/// influence, 1 on the first layer and falling by `step` a layer to 0, where the print is flat
/// at `top` (the highest floor under the first layer) plus its own height. On the first layer
/// each bead lies one layer height above the floor; above it, a bead is
/// `h + step·(top − floor)` thick, so `step` is the largest that keeps every bead within
/// `(1 + growth)·h`, the process's `floor_bead_growth`.
#[derive(Clone, Debug, PartialEq)]
pub struct Levelling {
    floor: std::sync::Arc<Floor>,
    top: f64,
    relief: f64,
    step: f64,
    z_first: f64,
    layer_height: f64,
}

impl Levelling {
    /// The levelling of a print whose first layer's nozzle path passes through `first` at
    /// height `z_first` (over a flat floor), layers `layer_height` apart, beads allowed to grow
    /// by `growth` of a layer height.
    pub fn new(
        floor: std::sync::Arc<Floor>,
        first: &[(Point2<f64>, usize)],
        name: impl Fn(usize) -> String,
        z_first: f64,
        layer_height: f64,
        growth: f64,
    ) -> Result<Levelling, FloorError> {
        let heights = first
            .iter()
            .map(|&(p, contour)| floor.height_for(p.x, p.y, || name(contour)))
            .collect::<Result<Vec<f64>, FloorError>>()?;
        Ok(Levelling::from_heights(
            floor,
            &heights,
            z_first,
            layer_height,
            growth,
        ))
    }

    /// [`Levelling::new`] from the floor's `heights` under the first layer (none: as if flat
    /// at the floor's z = 0).
    pub fn from_heights(
        floor: std::sync::Arc<Floor>,
        heights: &[f64],
        z_first: f64,
        layer_height: f64,
        growth: f64,
    ) -> Levelling {
        let top = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let low = heights.iter().copied().fold(f64::INFINITY, f64::min);
        let (top, relief) = if heights.is_empty() {
            (0.0, 0.0)
        } else {
            (top, top - low)
        };
        let step = if relief > 0.0 {
            (growth * layer_height / relief).min(1.0)
        } else {
            1.0
        };
        Levelling {
            floor,
            top,
            relief,
            step,
            z_first,
            layer_height,
        }
    }

    /// The thickest bead it lays, m: one layer height and the influence step's share of the
    /// relief.
    pub fn max_bead_height(&self) -> f64 {
        self.layer_height + self.step * self.relief
    }

    /// The floor.
    pub fn floor(&self) -> &std::sync::Arc<Floor> {
        &self.floor
    }

    /// The height of the bead a nozzle at `(x, y)` lays where over a flat floor it would be at
    /// `z`, on a layer `h` tall: from the floor under the `first` layer, from the layer below
    /// (at `z − h`, lifted the same way) under the others.
    pub fn bead_height(&self, x: f64, y: f64, z: f64, h: f64, first: bool) -> f64 {
        let below = if first {
            self.floor.height_clamped(x, y)
        } else {
            self.lift(x, y, z - h)
        };
        self.lift(x, y, z) - below
    }

    /// The world height of a nozzle at `(x, y)` that over a flat floor would be at `z`.
    #[inline]
    pub fn lift(&self, x: f64, y: f64, z: f64) -> f64 {
        let w = (1.0 - self.step * (z - self.z_first) / self.layer_height).clamp(0.0, 1.0);
        z + self.top + w * (self.floor.height_clamped(x, y) - self.top)
    }

    /// What the report says of it, with the base's steepest tilt over the plan (rad) and its
    /// limit (degrees).
    pub fn summary(&self, max_tilt: f64, limit_deg: f64) -> FloorSummary {
        let (points, spacing) = self.floor.shape();
        FloorSummary {
            file: self.floor.file.clone(),
            points,
            spacing_m: spacing,
            relief_m: self.relief,
            top_m: self.top,
            influence_step: self.step,
            layers_to_flat: (1.0 / self.step).ceil() as u32,
            max_bead_height_m: self.max_bead_height(),
            max_base_tilt_deg: max_tilt.to_degrees(),
            base_tilt_limit_deg: limit_deg,
        }
    }
}

/// The report's `plan.floor`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FloorSummary {
    /// The floor file.
    pub file: String,
    /// Grid points along x and y.
    pub points: [usize; 2],
    /// Grid spacing along x and y, m.
    pub spacing_m: [f64; 2],
    /// Highest minus lowest floor under the first layer, m.
    pub relief_m: f64,
    /// The highest floor under the first layer, m: the print levels out to this plus its height.
    pub top_m: f64,
    /// How much of the floor's shape each layer drops (1: the second layer is flat).
    pub influence_step: f64,
    /// Layers until the print's layers are flat.
    pub layers_to_flat: u32,
    /// The thickest bead the levelling lays, m.
    pub max_bead_height_m: f64,
    /// The base's steepest tilt over the plan, degrees.
    pub max_base_tilt_deg: f64,
    /// The robot file's limit (`base.max_floor_tilt`), degrees.
    pub base_tilt_limit_deg: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tilt_just_past_its_limit_prints_apart_from_it() {
        let e = FloorError::TooSteep {
            tilt_deg: 3.001,
            limit_deg: 3.0,
            x: 1.0,
            y: 2.0,
            what: "at t = 1.000 s".into(),
        };
        assert!(
            e.to_string().contains("tilts 3.001° under the base")
                && e.to_string().contains("limit of 3.000°"),
            "{e}"
        );
    }

    fn tilted() -> Floor {
        // z = 0.02·x − 0.01·y + 0.003·x·y on a 1 m grid: bilinear reproduces it exactly.
        let mut s = String::from("x,y,z\n");
        for j in -3..=3 {
            for i in -3..=3 {
                let (x, y) = (i as f64, j as f64);
                s += &format!("{x},{y},{}\n", 0.02 * x - 0.01 * y + 0.003 * x * y);
            }
        }
        parse_floor(&s, "t.csv").unwrap()
    }

    #[test]
    fn bilinear_between_points_and_nothing_outside() {
        let f = tilted();
        for (x, y) in [(0.3, -1.7), (2.9, 2.2), (-3.0, 3.0)] {
            let want = 0.02 * x - 0.01 * y + 0.003 * x * y;
            assert!((f.height(x, y).unwrap() - want).abs() < 1e-12, "{x} {y}");
        }
        assert!(f.height(3.01, 0.0).is_none());
        let e = f.height_for(0.0, -3.5, || "the nozzle".into()).unwrap_err();
        assert!(
            e.to_string()
                .contains("does not cover the nozzle at (0.000, -3.500)"),
            "{e}"
        );
    }

    #[test]
    fn the_stance_on_a_plane_is_the_planes_height_and_tilt() {
        // A plane z = 0.1 + 0.03·x + 0.02·y: the base's z axis must be its normal.
        let mut s = String::from("x,y,z\n");
        for j in -3..=3 {
            for i in -3..=3 {
                s += &format!("{i},{j},{}\n", 0.1 + 0.03 * i as f64 + 0.02 * j as f64);
            }
        }
        let f = parse_floor(&s, "p.csv").unwrap();
        let pose = BasePose {
            x: 0.4,
            y: -0.3,
            theta: 0.7,
        };
        let st = f.stance(&pose, 0.96, 0.79, &|| String::new()).unwrap();
        assert!((st.z - (0.1 + 0.03 * 0.4 - 0.02 * 0.3)).abs() < 1e-12);
        let t = crate::kinematics::base_transform_on(&pose, &st, 0.0);
        let n = t.rotation * nalgebra::Vector3::z();
        let want = nalgebra::Vector3::new(-0.03, -0.02, 1.0).normalize();
        assert!((n - want).norm() < 1e-12, "{n} vs {want}");
        assert!(
            (st.tilt() - (1.0 / (1.0f64 + 0.03 * 0.03 + 0.02 * 0.02).sqrt()).acos()).abs() < 1e-12
        );
    }
}
