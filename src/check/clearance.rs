//! The base footprint's clearance from the walls, in the plane: a rectangle against the
//! walls' centrelines widened by the bead.

use nalgebra::{Point2, Vector3};
use rstar::primitives::Line;
use rstar::{PointDistance, RTree};

use crate::kinematics::BasePose;
use crate::types::Contour;

/// Distance from the base footprint to the wall, in the plane.
pub struct Clearance2d {
    tree: RTree<Line<[f64; 2]>>,
    half: [f64; 2],
    pub(super) circumradius: f64,
    bead_half_width: f64,
}

impl Clearance2d {
    /// The walls are the contours' polylines with the bead's width; the footprint a
    /// rectangle `length × width` centred on the base.
    pub fn new(contours: &[Contour], bead_width: f64, length: f64, width: f64) -> Clearance2d {
        let mut lines = Vec::new();
        for c in contours {
            let mut points = c.points.clone();
            if c.closed
                && let Some(&first) = points.first()
            {
                points.push(first);
            }
            lines.extend(
                points
                    .windows(2)
                    .map(|w| Line::new([w[0].x, w[0].y], [w[1].x, w[1].y])),
            );
        }
        let half = [0.5 * length, 0.5 * width];
        Clearance2d {
            tree: RTree::bulk_load(lines),
            half,
            circumradius: half[0].hypot(half[1]),
            bead_half_width: 0.5 * bead_width,
        }
    }

    /// Gap between the footprint at `pose` and the bead's edge (negative: overlap), and the
    /// wall point nearest to the base.
    pub fn clearance(&self, pose: &BasePose) -> (f64, Point2<f64>) {
        let (d, wall) = self.nearest_wall(&Footprint::at(pose));
        (d - self.bead_half_width, wall)
    }

    /// Distance in the plane from `p` to the bead's edge (negative: over the bead), for a
    /// body held above the print: infinite without walls.
    pub fn point_gap(&self, p: [f64; 2]) -> f64 {
        self.tree
            .nearest_neighbor(&p)
            .map_or(f64::INFINITY, |l| l.distance_2(&p).sqrt())
            - self.bead_half_width
    }

    /// [`Clearance2d::clearance`] from the walls near the base's last search, while they
    /// certainly hold the nearest; else it searches again and keeps the walls near the base.
    /// The same gap, without a tree search at nearly every sample of a long straight run.
    pub fn clearance_near(&self, pose: &BasePose, near: &mut NearWalls) -> (f64, Point2<f64>) {
        self.clearance_from(&Footprint::at(pose), near)
    }

    /// The first of the base poses `pose(0), pose(1), …` whose gap is below `min_gap`, up to
    /// the first `None`; found without measuring every pose. The poses are `dt` apart, taken
    /// to move at up to twice the base-frame limits `max_velocity`, so after a gap `g` those
    /// that cannot have closed `g − min_gap` are passed over. A pose returned is one the
    /// checker measures below `min_gap` too; one reached faster may be passed over, and then
    /// the checks find it: this is a search, never a check.
    pub fn first_below(
        &self,
        dt: f64,
        max_velocity: &Vector3<f64>,
        min_gap: f64,
        mut pose: impl FnMut(usize) -> Option<BasePose>,
    ) -> Option<usize> {
        let v = max_velocity;
        let step = 2.0 * dt * (v.x.hypot(v.y) + v.z * self.circumradius);
        let mut near = NearWalls::default();
        let mut i = 0;
        while let Some(p) = pose(i) {
            let (gap, _) = self.clearance_near(&p, &mut near);
            if gap < min_gap {
                return Some(i);
            }
            // Poses `i + 1 ..= i + past` are certainly clear (none for a NaN gap or step).
            let past = ((gap - min_gap) / step).min(u32::MAX as f64);
            i += past as usize + 1;
        }
        None
    }

    /// [`Clearance2d::clearance_near`] in a frame whose heading is already taken (the
    /// checker has it for the base velocity), and whose search reuses it.
    pub(super) fn clearance_from(
        &self,
        frame: &Footprint,
        near: &mut NearWalls,
    ) -> (f64, Point2<f64>) {
        let pose = &frame.pose;
        near.travelled +=
            pose.distance_to(&near.last) + (pose.theta - near.last.theta).abs() * self.circumradius;
        near.last = *pose;
        let mut best = (f64::INFINITY, Point2::new(pose.x, pose.y));
        // The nearest line is no farther than the one nearest at the last call. A line whose
        // bound (see `NearWalls::bounds`) exceeds that distance cannot be the nearest: it is
        // passed over, the others are taken in the list's order, so the nearest found (the
        // first of the least distance) is the one a look at every line would find.
        let mut first = (f64::INFINITY, best.1);
        if let Some(line) = near.lines.get(near.nearest) {
            self.consider(frame, line, &mut first, f64::INFINITY);
        }
        let passed = first.0 + TIE + near.travelled;
        let mut nearest = near.nearest;
        for (i, (line, key)) in near.lines.iter().zip(&mut near.bounds).enumerate() {
            if *key <= passed {
                let before = best.0;
                let lower = self.consider(frame, line, &mut best, before.min(first.0));
                *key = key.max(lower + near.travelled);
                if best.0 < before {
                    nearest = i;
                }
            }
        }
        near.nearest = nearest;
        // A wall not in the list is more than `reach − moved` from the base centre, so more
        // than that less the circumradius from the footprint. (False for a NaN pose.)
        let moved = pose.distance_to(&near.centre);
        let certain = near.reach - moved - self.circumradius > best.0;
        if !certain {
            best = self.nearest_wall(frame);
            let reach = best.0 + self.circumradius + 2.0 * NEAR_SLACK;
            let lines: Vec<Line<[f64; 2]>> = (self.tree)
                .locate_within_distance([pose.x, pose.y], reach * reach)
                .copied()
                .collect();
            let from_centre: Vec<f64> = lines
                .iter()
                .map(|l| l.distance_2(&[pose.x, pose.y]).sqrt())
                .collect();
            let nearest = (0..from_centre.len())
                .min_by(|&a, &b| from_centre[a].total_cmp(&from_centre[b]))
                .unwrap_or(0);
            // The footprint is no nearer to a line than its distance from the base centre
            // less the circumradius.
            let bounds = from_centre.iter().map(|d| d - self.circumradius).collect();
            *near = NearWalls {
                centre: *pose,
                reach,
                lines,
                bounds,
                travelled: 0.0,
                last: *pose,
                nearest,
            };
        }
        (best.0 - self.bead_half_width, best.1)
    }

    /// The distance from the footprint to the nearest wall's centreline, and the point on it.
    fn nearest_wall(&self, frame: &Footprint) -> (f64, Point2<f64>) {
        let pose = &frame.pose;
        let mut best = (f64::INFINITY, Point2::new(pose.x, pose.y));
        for (line, d2) in self
            .tree
            .nearest_neighbor_iter_with_distance_2(&[pose.x, pose.y])
        {
            if d2.sqrt() - self.circumradius > best.0 {
                break;
            }
            let bound = best.0;
            self.consider(frame, line, &mut best, bound);
        }
        best
    }

    /// Keeps `line` in `best` if it is nearer the footprint than what `best` holds, and
    /// returns a lower bound on its distance (the distance itself, when measured). A line
    /// beyond one side of the footprint by more than `bound` (plus [`TIE`] for rounding) is
    /// farther than `bound` and passed over without its exact distance: the callers' bound is
    /// one the nearest line is within, so what `best` ends with is the same.
    #[inline]
    fn consider(
        &self,
        frame: &Footprint,
        line: &Line<[f64; 2]>,
        best: &mut (f64, Point2<f64>),
        bound: f64,
    ) -> f64 {
        let (a, b) = (frame.local(&line.from), frame.local(&line.to));
        let h = self.half;
        let beyond = |k: usize| (a[k].min(b[k]) - h[k]).max(-h[k] - a[k].max(b[k]));
        let outside = beyond(0).max(beyond(1));
        if outside > bound + TIE {
            return outside;
        }
        let (d, f) = segment_box_distance(a, b, h);
        if d < best.0 {
            let p = Point2::new(
                line.from[0] + f * (line.to[0] - line.from[0]),
                line.from[1] + f * (line.to[1] - line.from[1]),
            );
            *best = (d, p);
        }
        d
    }
}

/// How much further than the nearest wall (and the footprint's circumradius) the list of
/// [`NearWalls`] reaches, m: the base centre may move up to twice this far before the next
/// search (most of a second at print speed), and the list stays a few segments long.
const NEAR_SLACK: f64 = 0.05;

/// The walls within `reach` of `centre`, kept between samples by
/// [`Clearance2d::clearance_near`]. The default is empty, so the first call searches.
#[derive(Clone, Debug, Default)]
pub struct NearWalls {
    centre: BasePose,
    reach: f64,
    lines: Vec<Line<[f64; 2]>>,
    /// Per line, a lower bound on its distance from the footprint plus the `travelled` of
    /// when it was taken: less the `travelled` of now, still a lower bound, since no point of
    /// the footprint has moved farther since. One subtraction tells a line that cannot be the
    /// nearest, and it is raised whenever the line is looked at.
    bounds: Vec<f64>,
    /// How far a footprint point may have moved since the list was made, m: the base
    /// centre's steps plus its heading's times the circumradius.
    travelled: f64,
    /// The pose of the last call.
    last: BasePose,
    /// The line nearest at the last call.
    nearest: usize,
}

/// Slack of the bound by which [`Clearance2d::clearance_from`] passes over a line, m: far
/// above the rounding of the distances, so no line of the least distance is passed over.
const TIE: f64 = 1e-9;

/// A base pose's frame in the plane: world points to the footprint's axes.
pub(super) struct Footprint {
    pose: BasePose,
    sin: f64,
    cos: f64,
}

impl Footprint {
    fn at(pose: &BasePose) -> Footprint {
        Footprint::facing(pose, crate::geometry::trig::sin_cos(pose.theta))
    }

    /// With the heading's sine and cosine already taken.
    pub(super) fn facing(pose: &BasePose, (sin, cos): (f64, f64)) -> Footprint {
        Footprint {
            pose: *pose,
            sin,
            cos,
        }
    }

    #[inline]
    fn local(&self, p: &[f64; 2]) -> [f64; 2] {
        let (dx, dy) = (p[0] - self.pose.x, p[1] - self.pose.y);
        [
            self.cos * dx + self.sin * dy,
            -self.sin * dx + self.cos * dy,
        ]
    }
}

/// Distance from segment `a–b` to the box `|x| ≤ h0, |y| ≤ h1`, and the segment parameter of
/// the nearest point. Zero when they touch.
fn segment_box_distance(a: [f64; 2], b: [f64; 2], h: [f64; 2]) -> (f64, f64) {
    // Liang–Barsky: does the segment enter the box?
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let mut inside = true;
    for k in 0..2 {
        for (p, q) in [(-d[k], a[k] + h[k]), (d[k], h[k] - a[k])] {
            if p == 0.0 {
                if q < 0.0 {
                    inside = false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
    }
    if inside && t0 <= t1 {
        return (0.0, t0);
    }
    // Squared distances until the nearest is known: one square root, not six.
    let point_box = |p: [f64; 2]| {
        let dx = (p[0].abs() - h[0]).max(0.0);
        let dy = (p[1].abs() - h[1]).max(0.0);
        dx * dx + dy * dy
    };
    let mut best = (point_box(a), 0.0);
    let db = point_box(b);
    if db < best.0 {
        best = (db, 1.0);
    }
    let len2 = d[0] * d[0] + d[1] * d[1];
    if len2 > 0.0 {
        for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let c = [sx * h[0], sy * h[1]];
            let f = (((c[0] - a[0]) * d[0] + (c[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0);
            let (ex, ey) = (a[0] + f * d[0] - c[0], a[1] + f * d[1] - c[1]);
            let dist2 = ex * ex + ey * ey;
            if dist2 < best.0 {
                best = (dist2, f);
            }
        }
    }
    (best.0.sqrt(), best.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_box_distances() {
        let h = [1.0, 0.5];
        // Crossing the box.
        assert_eq!(segment_box_distance([-2.0, 0.0], [2.0, 0.0], h).0, 0.0);
        // Parallel above it.
        let (d, _) = segment_box_distance([-2.0, 1.5], [2.0, 1.5], h);
        assert!((d - 1.0).abs() < 1e-12);
        // Diagonal, nearest to a corner.
        let (d, _) = segment_box_distance([2.0, 0.5], [1.0, 1.5], h);
        assert!((d - 0.5f64.sqrt()).abs() < 1e-12, "{d}");
        // Inside entirely.
        assert_eq!(segment_box_distance([0.1, 0.1], [0.2, 0.2], h).0, 0.0);
    }

    #[test]
    fn clearance_of_a_rotated_footprint() {
        // A wall along x at y = 1; base at the origin rotated 90°: its long side points at it.
        let wall = Contour {
            points: vec![Point2::new(-5.0, 1.0), Point2::new(5.0, 1.0)],
            closed: false,
        };
        let c = Clearance2d::new(&[wall], 0.02, 0.96, 0.793);
        let (gap, _) = c.clearance(&BasePose {
            x: 0.0,
            y: 0.0,
            theta: std::f64::consts::FRAC_PI_2,
        });
        assert!((gap - (1.0 - 0.48 - 0.01)).abs() < 1e-12, "{gap}");
        let (gap, _) = c.clearance(&BasePose {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        });
        assert!((gap - (1.0 - 0.3965 - 0.01)).abs() < 1e-12, "{gap}");
    }

    #[test]
    fn a_points_gap_is_its_distance_to_the_nearest_wall_less_half_the_bead() {
        let wall = Contour {
            points: vec![
                Point2::new(-5.0, 1.0),
                Point2::new(5.0, 1.0),
                Point2::new(5.0, 3.0),
            ],
            closed: false,
        };
        let c = Clearance2d::new(&[wall], 0.02, 0.96, 0.793);
        assert!((c.point_gap([0.0, 0.0]) - 0.99).abs() < 1e-12);
        assert!((c.point_gap([6.0, 2.5]) - 0.99).abs() < 1e-12);
        assert!((c.point_gap([8.0, 7.0]) - (5.0f64 - 0.01)).abs() < 1e-12);
        assert_eq!(
            Clearance2d::new(&[], 0.02, 0.96, 0.793).point_gap([0.0, 0.0]),
            f64::INFINITY
        );
    }

    /// A wavy closed wall of many segments, the Ridgeback's footprint beside it.
    fn wavy_wall() -> Clearance2d {
        let points = (0..400)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 400.0;
                let r = 1.5 + 0.2 * (7.0 * a).sin();
                Point2::new(r * a.cos(), 0.6 * r * a.sin())
            })
            .collect();
        let wall = Contour {
            points,
            closed: true,
        };
        Clearance2d::new(&[wall], 0.02, 0.96, 0.793)
    }

    #[test]
    fn the_near_walls_give_the_full_searchs_gap() {
        // A wavy closed wall of many segments, and a base wandering along and across it,
        // turning, sometimes jumping.
        let c = wavy_wall();
        let mut uniform = crate::sweep(0x51_7cc1_b727_220a);
        let mut near = NearWalls::default();
        let (mut searches, mut centre) = (0, None);
        let mut pose = BasePose {
            x: 2.2,
            y: 0.0,
            theta: 0.3,
        };
        for i in 0..20_000 {
            let a = i as f64 * 1e-3;
            pose = if i % 5000 == 4999 {
                BasePose {
                    x: 3.0 * uniform() - 1.5,
                    y: 2.0 * uniform() - 1.0,
                    theta: 6.0 * uniform(),
                }
            } else {
                BasePose {
                    x: pose.x - 0.002 * a.sin() + 1e-3 * (uniform() - 0.5),
                    y: pose.y + 0.002 * a.cos() + 1e-3 * (uniform() - 0.5),
                    theta: pose.theta + 0.004 * (uniform() - 0.3),
                }
            };
            let (full, wall) = c.clearance(&pose);
            let (gap, at) = c.clearance_near(&pose, &mut near);
            assert_eq!(gap, full, "sample {i} at {pose:?}");
            // Overlapping, every wall point inside the footprint is as near as any.
            if full > -0.01 {
                assert!((at - wall).norm() < 1e-9, "sample {i}: {at} vs {wall}");
            }
            if centre != Some(near.centre) {
                searches += 1;
                centre = Some(near.centre);
            }
        }
        // The lists are kept for many samples, or the test shows nothing.
        assert!(searches < 2_000, "{searches} searches");
    }

    #[test]
    fn the_screen_finds_the_first_pose_below_as_a_scan_of_every_pose_does() {
        // A base driving out of the wavy wall at a print's pace, turning,
        // sampled at 1 kHz and at 100 Hz.
        let c = wavy_wall();
        let limits = Vector3::new(1.1, 1.1, 2.0);
        let at = |t: f64| BasePose {
            x: 0.3 * t,
            y: 0.05 * (3.0 * t).sin(),
            theta: 0.5 * t,
        };
        for dt in [1e-3, 1e-2] {
            let n = (4.0 / dt) as usize;
            for min_gap in [-1.0, 0.0, 0.05, 0.2, 0.3, 10.0] {
                let scan = (0..n).find(|&i| c.clearance(&at(i as f64 * dt)).0 < min_gap);
                let mut asked = Vec::new();
                let found = c.first_below(dt, &limits, min_gap, |i| {
                    asked.push(i);
                    (i < n).then(|| at(i as f64 * dt))
                });
                assert_eq!(found, scan, "dt {dt}, gap {min_gap}");
                // Nothing past the first `None` nor past the pose found is asked for, and
                // where the gap stays clear many poses are passed over.
                let (&last, before) = asked.split_last().unwrap();
                match found {
                    Some(i) => assert_eq!(last, i),
                    None => assert!(last >= n),
                }
                assert!(before.iter().all(|&i| i < n));
                assert!(asked.windows(2).all(|w| w[0] < w[1]));
                if min_gap < 0.0 && dt == 1e-3 {
                    assert!(asked.len() < n / 10, "{} of {n} poses", asked.len());
                }
            }
        }
    }
}
