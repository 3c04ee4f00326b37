//! Stage 2: the path of the base centre, and how it keeps pace with the nozzle.
//!
//! **Geometry.** The base drives on a *ring* around the wall at lateral distance `offset`, on
//! the wall's right-hand side, so the wall is on the base's left (+y of `base_link`) where the
//! arm reaches. Closed contours are printed counter-clockwise, which puts the base outside. The
//! ring ([`Ring`]) is the boundary of `erode(dilate(S, offset + r), r)` with `S` the union of
//! every wall of the print (closed contours filled), so one ring runs around a specimen of
//! several contours and every contour's base path is a part of it; `r` is the
//! *corner fillet*: this is the `offset`-dilation of the wall's morphological closing, so it is
//! at least `offset` from the wall everywhere, its convex corners are arcs of radius `offset`
//! and its concave corners arcs of radius `r`. Every corner is round, so the heading (the ring's
//! tangent) is continuous. The polygon offsets come from `geo`'s `Buffer`, not hand-rolled code.
//!
//! **Synchronisation.** Every ring point projects onto the contour at some arc length; the
//! inverse of that projection, `F(s)`, is the ring position abeam of nozzle position `s`. It is
//! monotone but has jumps at convex corners (the whole arc projects onto the corner) and flats
//! at concave ones. The base follows `h(s)`, the average of `F` over `s ± window` under a
//! triangular kernel (the box filter applied twice): C¹, monotone, abeam of the nozzle on
//! straight runs, and it spreads each corner's arc over `2·window` of nozzle travel so the base
//! turns a corner at a bounded speed and acceleration. `h` is a piecewise cubic, tabulated
//! once per path (`Staircase::averaged`).

mod curve;
mod follow;
mod offset;
mod search;
mod staircase;
mod union;

pub use follow::BasePath;
pub use search::{OffsetRing, comfortable_offsets, offsets};

use std::sync::Arc;

use nalgebra::{Point2, Vector2};

use super::{BaseMotion, BasePathError, BaseTravel};
use crate::geometry::polyline::{Cursor, cumulative};
use crate::kinematics::BasePose;
use crate::memo::{Memo, contour_bits};
use crate::types::Contour;
use curve::{headings, resample, smooth, spline};
use offset::{is_convex, ring_around};
use staircase::{Averaged, Staircase};

/// Spacing of the resampled ring, m. Fine enough that the chord error of the ring's arcs
/// (spacing² / 8R, about 6 µm at R = 0.5 m) is far below any clearance that matters.
pub(super) const RING_SPACING: f64 = 0.005;

/// Half-width, in ring samples, of the moving average that smooths the ring (±2 cm). The
/// buffer's arcs are polygons; without it the heading would step at every polygon vertex.
/// The average moves the ring inward by about w²/6R (0.1 mm at R = 0.5 m).
const SMOOTHING: usize = 4;

/// How the base path is built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BasePathParams {
    /// Lateral distance from the nozzle path to the base centre, m.
    pub offset: f64,
    /// Radius by which concave corners of the ring are rounded, m.
    pub fillet: f64,
    /// Half-width of the synchronisation kernel for the base's position, m of nozzle travel.
    pub window: f64,
    /// Half-width of the kernel for the base's heading, m of nozzle travel.
    pub heading_window: f64,
    /// How far ahead of the base centre the arm's J1 axis is, m: the base runs this much
    /// behind the point abeam of the nozzle, so the arm, not the base centre, is abeam.
    pub lead: f64,
}

/// The closed path the base drives on, around the whole specimen: every contour's base path
/// is a part of it, and travel moves between contours run along it.
#[derive(Clone, Debug)]
pub struct Ring {
    /// Resampled, smoothed, counter-clockwise; the first point repeated at the end.
    points: Vec<Point2<f64>>,
    cum: Vec<f64>,
    /// For the spline's search of `cum`.
    cursor: Cursor,
    /// Unwrapped tangent heading over three laps (from −1 to 2), averaged over
    /// ±[`TRAVEL_HEADING_WINDOW`] so that travel moves turn into the ring's corners gradually.
    heading: Averaged,
    /// Whether the offset polygon turns one way only: then no fillet changes it.
    convex: bool,
}

/// Half-width of the average of the ring's heading that travel moves follow, m. At a convex
/// corner of the ring (radius `offset`, 0.5 m) the tangent's rate of turn steps from 0 to
/// v/R; spread over 2 × 0.25 m, the yaw acceleration at the travel moves' top base speed
/// (half the limit, 0.55 m/s) stays near 0.6 rad/s², within half its limit.
const TRAVEL_HEADING_WINDOW: f64 = 0.25;

impl Ring {
    /// The ring at `params.offset` around all of `contours` (see the module doc): one loop
    /// around their union, or an error if the offset splits it.
    /// Built once per thread for the same walls, offset and fillet (see [`crate::memo`]).
    pub fn around(contours: &[Contour], params: BasePathParams) -> Result<Ring, BasePathError> {
        thread_local! {
            /// The rings of one print's walls, up to 250,000 ring points (about 40 MB: some
            /// 150 rings the paper specimen's size).
            static RINGS: Memo<Vec<u64>, [u64; 2], Result<Ring, BasePathError>> =
                const { Memo::new(250_000) };
        }
        let walls = contour_bits(contours);
        let key = [params.offset.to_bits(), params.fillet.to_bits()];
        let weight = |r: &Result<Ring, BasePathError>| r.as_ref().map_or(1, |r| r.points.len());
        RINGS.with(|rings| rings.get_or(walls, key, weight, || Ring::build(contours, params)))
    }

    fn build(contours: &[Contour], params: BasePathParams) -> Result<Ring, BasePathError> {
        let ring = ring_around(contours, params)?;
        let convex = is_convex(&ring);
        let points = smooth(&resample(&ring, RING_SPACING), SMOOTHING);
        let cum = cumulative(&points);
        let raw = headings(&points, true);
        let (len, tau) = (*cum.last().unwrap(), std::f64::consts::TAU);
        let knots: Vec<(f64, f64)> = [-1.0, 0.0, 1.0]
            .iter()
            .flat_map(|lap| {
                cum.iter()
                    .zip(&raw)
                    .take(cum.len() - 1)
                    .map(move |(c, h)| (c + lap * len, h + lap * tau))
            })
            .collect();
        Ok(Ring {
            points,
            cursor: Cursor::default(),
            cum,
            heading: Staircase::new(&knots, 0.0).averaged(TRAVEL_HEADING_WINDOW),
            convex,
        })
    }

    /// Whether the ring has no concave corner. The fillet only rounds concave corners (the
    /// closing of a convex set is itself), so every fillet gives this ring, up to the
    /// polygon offsets' rounding.
    pub fn is_convex(&self) -> bool {
        self.convex
    }

    /// The base path and synchronisation map of one of the contours the ring runs around.
    pub fn follow(
        &self,
        contour: &Contour,
        params: BasePathParams,
    ) -> Result<BasePath, BasePathError> {
        BasePath::on_ring(contour, self, params)
    }

    /// Length of the loop, m.
    pub fn length(&self) -> f64 {
        *self.cum.last().unwrap()
    }

    /// The ring's points (the first repeated at the end), for reports and plots.
    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// Ring arc length of the ring point nearest to `p`.
    fn project(&self, p: &Point2<f64>) -> f64 {
        let mut best = (f64::INFINITY, 0.0);
        for (i, w) in self.points.windows(2).enumerate() {
            let ab = w[1] - w[0];
            let len2 = ab.norm_squared();
            let f = if len2 > 0.0 {
                ((p - w[0]).dot(&ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (w[0] + ab * f - p).norm_squared();
            if d < best.0 {
                best = (d, self.cum[i] + f * (self.cum[i + 1] - self.cum[i]));
            }
        }
        best.1
    }

    /// The point at unwrapped arc length `sigma`.
    fn point(&self, sigma: f64) -> Point2<f64> {
        spline(
            &self.points,
            &self.cum,
            sigma.rem_euclid(self.length()),
            true,
            &self.cursor,
        )
    }

    /// The (averaged) tangent heading at unwrapped arc length `sigma`, unwrapped: 2π more
    /// per lap.
    fn heading(&self, sigma: f64) -> f64 {
        let len = self.length();
        let laps = (sigma / len).floor();
        self.heading.at(sigma - laps * len) + laps * std::f64::consts::TAU
    }

    /// The move from pose `a` to pose `b` the short way round the ring.
    ///
    /// The base slides along the ring, heading along its tangent, while the offsets of `a`
    /// and `b` from the ring in position and heading (the base stands beside the ring where a
    /// path leaves it, at the end of an open wall, and turns ahead of the tangent near
    /// corners) fade from one to the other. So it turns with the ring, and its footprint stays
    /// as clear of the specimen as on the ring. The whole number of turns in `b`'s heading
    /// that keeps the heading's offset from the tangent continuous is [`RingTravel::turns`],
    /// which the caller adds to every pose after the move, so the heading never spins a
    /// full turn back.
    pub fn travel(&self, a: &BasePose, b: &BasePose) -> RingTravel {
        let len = self.length();
        let (pa, pb) = (Point2::new(a.x, a.y), Point2::new(b.x, b.y));
        let (sa, sb) = (self.project(&pa), self.project(&pb));
        let mut ds = (sb - sa).rem_euclid(len);
        if ds > 0.5 * len {
            ds -= len;
        }
        let tau = std::f64::consts::TAU;
        let off_a = a.theta - self.heading(sa);
        let turns = ((off_a - (b.theta - self.heading(sa + ds))) / tau).round();
        RingTravel {
            sigma: sa,
            dsigma: ds,
            from: pa - self.point(sa),
            to: pb - self.point(sa + ds),
            theta: (off_a, b.theta + turns * tau - self.heading(sa + ds)),
            ring_turn: self.heading(sa + ds) - self.heading(sa),
            turns: turns as i64,
        }
    }

    /// The pose on `travel` at fraction `f` (0 at its start, 1 at its end).
    pub fn travel_pose(&self, travel: &RingTravel, f: f64) -> BasePose {
        let sigma = travel.sigma + f * travel.dsigma;
        let p = self.point(sigma) + travel.from * (1.0 - f) + travel.to * f;
        BasePose {
            x: p.x,
            y: p.y,
            theta: self.heading(sigma) + travel.theta.0 * (1.0 - f) + travel.theta.1 * f,
        }
    }
}

/// A base move along the ring between two poses (see [`Ring::travel`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RingTravel {
    sigma: f64,
    dsigma: f64,
    /// Offsets from the ring at both ends: position, and heading from the tangent.
    from: Vector2<f64>,
    to: Vector2<f64>,
    theta: (f64, f64),
    /// The tangent's turn along the move, rad.
    ring_turn: f64,
    /// Whole turns to add to the heading of the pose the move ends at (and to every pose
    /// after it).
    pub turns: i64,
}

impl RingTravel {
    /// How far the base drives, m (along the ring, plus the change of its offset from it).
    pub fn distance(&self) -> f64 {
        self.dsigma.abs() + (self.to - self.from).norm()
    }

    /// How far the base turns, rad.
    pub fn turn(&self) -> f64 {
        (self.ring_turn + self.theta.1 - self.theta.0).abs()
    }
}

/// The base motion of a whole print on one ring: each contour's synchronisation on it, and
/// travel moves along it.
#[derive(Clone, Debug)]
pub struct RingMotion {
    ring: Arc<Ring>,
    paths: Vec<BasePath>,
}

impl RingMotion {
    /// The motion of `paths`, each built on `ring`.
    pub fn new(ring: Ring, paths: Vec<BasePath>) -> RingMotion {
        RingMotion {
            ring: Arc::new(ring),
            paths,
        }
    }

    /// The ring.
    pub fn ring(&self) -> &Ring {
        &self.ring
    }

    /// Every contour's base path.
    pub fn paths(&self) -> &[BasePath] {
        &self.paths
    }
}

impl BaseMotion for RingMotion {
    fn pose(&self, path: usize, lap: i64, s: f64) -> BasePose {
        self.paths[path].pose_at(lap, s)
    }

    fn travel(&self, from: &BasePose, to: &BasePose) -> Arc<dyn BaseTravel> {
        Arc::new(OnRing {
            ring: Arc::clone(&self.ring),
            travel: self.ring.travel(from, to),
        })
    }
}

/// A travel move on its ring.
#[derive(Debug)]
struct OnRing {
    ring: Arc<Ring>,
    travel: RingTravel,
}

impl BaseTravel for OnRing {
    fn pose(&self, f: f64) -> BasePose {
        self.ring.travel_pose(&self.travel, f)
    }

    fn turns(&self) -> i64 {
        self.travel.turns
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Polyline;
    use crate::geometry::angle::wrap_angle;

    fn rect(w: f64, h: f64) -> Contour {
        Contour {
            points: vec![
                Point2::new(0.0, 0.0),
                Point2::new(w, 0.0),
                Point2::new(w, h),
                Point2::new(0.0, h),
            ],
            closed: true,
        }
    }

    const PARAMS: BasePathParams = BasePathParams {
        offset: 0.55,
        fillet: 0.5,
        window: 0.25,
        heading_window: 0.25,
        lead: 0.0,
    };

    #[test]
    fn ring_around_a_rectangle_is_offset_and_rounded() {
        let path = BasePath::new(&rect(2.1, 0.45), PARAMS).unwrap();
        // Perimeter of the offset of a convex polygon: P + 2π·offset.
        let expect = 2.0 * (2.1 + 0.45) + std::f64::consts::TAU * 0.55;
        assert!((path.length() - expect).abs() < 0.01, "{}", path.length());
        let poly = Polyline::new(&rect(2.1, 0.45));
        for p in path.points() {
            let (_, d) = poly.project(p);
            assert!(
                (d - 0.55).abs() < 2e-3,
                "ring point {p} at {d} from the wall"
            );
        }
    }

    #[test]
    fn only_a_ring_with_concave_corners_depends_on_the_fillet() {
        let ring = |c: &Contour, fillet: f64| {
            Ring::around(std::slice::from_ref(c), BasePathParams { fillet, ..PARAMS }).unwrap()
        };
        let square = rect(2.1, 0.45);
        let lengths: Vec<f64> = [0.0, 0.25, 0.5, 1.0]
            .iter()
            .map(|&f| {
                let r = ring(&square, f);
                assert!(r.is_convex(), "fillet {f}");
                r.length()
            })
            .collect();
        // The same ring, up to the polygon offsets' rounding.
        for l in &lengths {
            assert!((l - lengths[0]).abs() < 1e-3, "{lengths:?}");
        }
        // An L: the inner corner is concave at a 2 m arm, whatever the fillet; a larger
        // fillet shortens the ring.
        let l = Contour {
            points: [
                (0.0, 0.0),
                (3.0, 0.0),
                (3.0, 1.0),
                (1.0, 1.0),
                (1.0, 3.0),
                (0.0, 3.0),
            ]
            .map(|(x, y)| Point2::new(x, y))
            .to_vec(),
            closed: true,
        };
        let (sharp, round) = (ring(&l, 0.0), ring(&l, 1.0));
        assert!(!sharp.is_convex() && !round.is_convex());
        assert!(
            sharp.length() - round.length() > 0.1,
            "{} {}",
            sharp.length(),
            round.length()
        );
    }

    #[test]
    fn base_is_abeam_on_straight_runs_and_heads_along_them() {
        let path = BasePath::new(&rect(2.1, 0.45), PARAMS).unwrap();
        // Middle of the bottom edge: nozzle at (1.05, 0), base at (1.05, -0.55), heading +x.
        let pose = path.pose_at(0, 1.05);
        assert!((pose.x - 1.05).abs() < 2e-3, "{pose:?}");
        assert!((pose.y + 0.55).abs() < 2e-3, "{pose:?}");
        assert!(wrap_angle(pose.theta).abs() < 1e-2, "{pose:?}");
        // A lap later the heading has turned a full turn more, at the same place.
        let next = path.pose_at(1, 1.05);
        assert!((next.x - pose.x).abs() < 1e-9);
        assert!((next.theta - pose.theta - std::f64::consts::TAU).abs() < 1e-9);
    }

    #[test]
    fn sync_map_is_monotone_and_continuous_across_layers() {
        let path = BasePath::new(&rect(2.1, 0.45), PARAMS).unwrap();
        let p = 2.0 * (2.1 + 0.45);
        let mut last = f64::NEG_INFINITY;
        for i in 0..=5000 {
            let s = p * i as f64 / 5000.0;
            let sigma = path.sigma_at(s);
            assert!(sigma >= last - 1e-12);
            last = sigma;
        }
        let end = path.pose_at(0, p);
        let start = path.pose_at(1, 0.0);
        assert!((end.x - start.x).abs() < 1e-9 && (end.theta - start.theta).abs() < 1e-9);
    }

    #[test]
    fn a_travel_slides_along_the_ring_without_spinning_round() {
        let ring = Ring::around(&[rect(2.1, 0.45)], PARAMS).unwrap();
        let len = ring.length();
        // Just before and just after the ring's start, heading along it; `b`'s heading a
        // whole turn off, as the heading of a later lap would be.
        let pose = |sigma: f64, extra: f64| {
            let p = ring.point(sigma);
            BasePose {
                x: p.x,
                y: p.y,
                theta: ring.heading(sigma) + extra,
            }
        };
        let (a, b) = (pose(len - 0.3, 0.0), pose(0.2, -std::f64::consts::TAU));
        let t = ring.travel(&a, &b);
        // The short way: forwards over the start, 0.5 m.
        assert!((t.distance() - 0.5).abs() < 1e-6, "{}", t.distance());
        let (start, end) = (ring.travel_pose(&t, 0.0), ring.travel_pose(&t, 1.0));
        assert!((start.x - a.x).hypot(start.y - a.y) < 1e-9);
        assert!((start.theta - a.theta).abs() < 1e-9);
        assert!((end.x - b.x).hypot(end.y - b.y) < 1e-9);
        // It ends at `b`'s heading plus the turns that keep it continuous: no spin.
        let tau = std::f64::consts::TAU;
        assert!((end.theta - (b.theta + t.turns as f64 * tau)).abs() < 1e-9);
        // Both ends head along the ring, so the base turns by just the ring's turn between them.
        let ring_turn = ring.heading(0.2 + len) - ring.heading(len - 0.3);
        assert!(ring_turn.abs() < 1.0, "{ring_turn}");
        assert!(
            (end.theta - start.theta - ring_turn).abs() < 1e-9,
            "{start:?} {end:?}"
        );
        // Every point on the way stays `offset` from the wall.
        let poly = Polyline::new(&rect(2.1, 0.45));
        for k in 0..=20 {
            let p = ring.travel_pose(&t, k as f64 / 20.0);
            let (_, d) = poly.project(&Point2::new(p.x, p.y));
            assert!((d - 0.55).abs() < 3e-3, "{k}: {d}");
        }
    }

    #[test]
    fn a_bend_tighter_than_the_offset_is_followed_by_no_larger_offset_or_fillet() {
        // An open S of two half circles of radius 0.4 m, a chord every 2 cm. The plain ring
        // at 0.482 m (the smallest offset the robot file allows) is not abeam the inside of
        // the first bend, and no larger offset or fillet is: what lets the ring strategy give
        // up after the plain ring at its smallest offset.
        let points = crate::s_wall(60);
        let s = Contour {
            points,
            closed: false,
        };
        for offset in [0.482, 0.6, 0.8] {
            for fillet in [0.0, 0.25, 0.5, 1.0] {
                let params = BasePathParams {
                    offset,
                    fillet,
                    ..PARAMS
                };
                let followed = Ring::around(std::slice::from_ref(&s), params)
                    .and_then(|ring| ring.follow(&s, params));
                assert!(
                    matches!(followed, Err(BasePathError::DoesNotFollow { .. })),
                    "offset {offset}, fillet {fillet}: {followed:?}"
                );
            }
        }
        // A straight wall of the same length is followed at the smallest offset.
        let straight = Contour {
            points: vec![Point2::new(0.0, 0.0), Point2::new(2.5, 0.0)],
            closed: false,
        };
        let params = BasePathParams {
            offset: 0.482,
            fillet: 0.0,
            ..PARAMS
        };
        assert!(BasePath::new(&straight, params).is_ok());
    }

    #[test]
    fn open_wall_keeps_the_base_on_its_right() {
        let wall = Contour {
            points: vec![Point2::new(0.0, 0.0), Point2::new(1.5, 0.0)],
            closed: false,
        };
        let path = BasePath::new(&wall, PARAMS).unwrap();
        for p in path.points() {
            assert!(p.y < -0.5, "{p}");
        }
        let pose = path.pose_at(0, 0.75);
        assert!((pose.x - 0.75).abs() < 2e-3 && (pose.y + 0.55).abs() < 2e-3);
    }
}
