//! Stage 4: the arm's joints, by differential IK inside one IK class.
//!
//! The task is 5-DoF: the tip position (3) and the nozzle axis pointing straight down (2). The
//! spin about the axis is free. The base is planar, so "down" is `-Z` in the base frame too, and
//! a tilt of the axis is an angular velocity about base X or Y: the task Jacobian is simply rows
//! 0–4 of the geometric Jacobian (linear velocity, then ω_x, ω_y).
//!
//! Each sample takes one damped-least-squares step from the current joints to the *next*
//! target, `Δq = Jᵀ(JJᵀ + λ²I)⁻¹ e`, where `e` is measured from the forward kinematics of the
//! current joints. Measuring from the true pose rather than integrating velocities is the drift
//! correction: errors never accumulate. The remaining DoF (the spin) is spent in the null space
//! on keeping every joint near the middle of its range, which is what keeps the wrist and the
//! forearm roll away from their limits over a whole print.
//!
//! The start configuration comes from closed-form OPW IK in the requested class, choosing the
//! spin that leaves the largest joint-limit margin; spins that tie on it (within 1e-9) are
//! told apart by the sum of the margins, not by rounding.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3, Vector5};
use thiserror::Error;

use crate::kinematics::{Arm, IkClass, Joints, nozzle_down};

/// Tuning of the differential IK.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkParams {
    /// Damping λ² of the least-squares step; small, it only matters near singularities.
    pub damping: f64,
    /// Rate, 1/s, at which the null-space motion pulls joints toward mid-range.
    pub centring_rate: f64,
    /// Sample period, s (the null-space step scales with it, so plans do not depend on rate).
    pub dt: f64,
}

/// The outcome of one IK sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSample {
    /// Joints after the step.
    pub q: Joints,
    /// Tip position error after the step, m.
    pub position_error: f64,
    /// Tilt of the nozzle axis from straight down after the step, rad.
    pub axis_error: f64,
    /// Tip position reached, base frame.
    pub tip: Point3<f64>,
    /// Yoshikawa manipulability of the 5-DoF task Jacobian.
    pub manipulability: f64,
}

/// The start pose cannot be reached in the requested class.
#[derive(Debug, Error, PartialEq)]
pub enum IkStartError {
    /// No spin of the nozzle gives an OPW solution in the class within the joint limits.
    #[error(
        "the start point ({x:.3}, {y:.3}, {z:.3}) m in the base frame has no IK solution in class \
         {class} within the joint limits"
    )]
    Unreachable {
        /// Target, base frame.
        x: f64,
        /// Target, base frame.
        y: f64,
        /// Target, base frame.
        z: f64,
        /// The class asked for.
        class: IkClass,
    },
}

/// Differential IK state: the current joints and their kinematics.
#[derive(Clone, Debug)]
pub struct DiffIk<'a> {
    arm: &'a Arm,
    params: IkParams,
    q: Joints,
    /// The kinematics at `q`.
    at: Rows,
    mid: Joints,
    inv_half_range_sq: Joints,
    /// Where the nozzle must point, base frame: straight down, unless the base stands tilted
    /// on an uneven floor and the nozzle keeps to the world's vertical.
    down: Vector3<f64>,
}

impl<'a> DiffIk<'a> {
    /// Starts at `target` (base frame) in `class`, by closed-form IK.
    pub fn start(
        arm: &'a Arm,
        class: IkClass,
        target: &Point3<f64>,
        params: IkParams,
    ) -> Result<DiffIk<'a>, IkStartError> {
        DiffIk::start_along(arm, class, target, &-Vector3::z(), params)
    }

    /// [`DiffIk::start`] with the nozzle along `down` (a unit vector, base frame).
    pub fn start_along(
        arm: &'a Arm,
        class: IkClass,
        target: &Point3<f64>,
        down: &Vector3<f64>,
        params: IkParams,
    ) -> Result<DiffIk<'a>, IkStartError> {
        let turn = (*down != -Vector3::z())
            .then(|| UnitQuaternion::rotation_between(&-Vector3::z(), down))
            .flatten();
        let pose = |psi: f64| {
            let p = nozzle_down(target, psi);
            match turn {
                Some(r) => Isometry3::from_parts(p.translation, r * p.rotation),
                None => p,
            }
        };
        let mid = (arm.lower() + arm.upper()) * 0.5;
        let half = (arm.upper() - arm.lower()) * 0.5;
        // The smallest joint margin (a fraction of the half range), then their sum.
        let margins = |q: &Joints| -> (f64, f64) {
            arm.limit_margins(q)
                .fold((f64::INFINITY, 0.0), |(low, sum), m| (low.min(m), sum + m))
        };
        // Nozzle down, the spin turns J6 alone, so spins whose smallest margin is another
        // joint's tie on it in exact arithmetic: rounding must not pick among them (a
        // picometre's nudge of the target would swing J6 by a turn). Of tied spins the one
        // with the larger sum, J6 nearest mid-range, wins.
        const TIE: f64 = 1e-9;
        let mut best: Option<((f64, f64), Joints)> = None;
        for k in 0..72 {
            let psi = -std::f64::consts::PI + k as f64 * std::f64::consts::TAU / 72.0;
            if let Some(q) = arm.inverse_in(&pose(psi), class) {
                let (low, sum) = margins(&q);
                let better = |&((b_low, b_sum), _): &((f64, f64), Joints)| {
                    low > b_low + TIE || (low > b_low - TIE && sum > b_sum + TIE)
                };
                if best.as_ref().is_none_or(better) {
                    best = Some(((low, sum), q));
                }
            }
        }
        let Some((_, q)) = best else {
            return Err(IkStartError::Unreachable {
                x: target.x,
                y: target.y,
                z: target.z,
                class,
            });
        };
        Ok(DiffIk {
            arm,
            params,
            q,
            at: Rows::new(arm, &q, params.damping),
            mid,
            inv_half_range_sq: half.map(|h| 1.0 / (h * h)),
            down: *down,
        })
    }

    /// Points the nozzle along `down` (a unit vector, base frame) from the next step on.
    pub fn set_down(&mut self, down: Vector3<f64>) {
        self.down = down;
    }

    /// The current joints.
    pub fn joints(&self) -> &Joints {
        &self.q
    }

    /// Errors and dexterity of the current joints against `target`.
    pub fn evaluate(&self, target: &Point3<f64>) -> IkSample {
        let tip = Point3::from(self.at.pose.translation.vector);
        let axis = z_axis(&self.at.pose.rotation);
        IkSample {
            q: self.q,
            position_error: (target - tip).norm(),
            axis_error: tilt_from(&axis, &self.down),
            tip,
            manipulability: self.at.manipulability,
        }
    }

    /// Moves the joints to `target` (base frame) in one damped least-squares step.
    ///
    /// `effort` (0–1) scales the null-space pull: the caller passes the nozzle's speed as a
    /// fraction of the print speed, so the pull fades in and out with the motion instead of
    /// starting as a step in joint velocity when the nozzle sets off.
    pub fn step(&mut self, target: &Point3<f64>, effort: f64) -> IkSample {
        let tip = self.at.pose.translation.vector;
        let axis = z_axis(&self.at.pose.rotation);
        let tilt = axis.cross(&self.down);
        let dp = target.coords - tip;
        let e = Vector5::new(dp.x, dp.y, dp.z, tilt.x, tilt.y);
        let jt = &self.at.jt;
        let Some(damped) = &self.at.damped else {
            // JJᵀ + λ²I is positive definite for λ² > 0; keep the joints if it is not.
            return self.evaluate(target);
        };
        // Null space: pull toward mid-range, projected so the task is not disturbed. The step
        // `J⁺e + (z − J⁺Jz)` is taken as `J⁺(e − Jz) + z`: one solve instead of two. The
        // products are written out over the fixed sizes, as in `task_rows`.
        let pull = -(self.params.centring_rate * self.params.dt * effort.clamp(0.0, 1.0));
        let z: [f64; 6] =
            std::array::from_fn(|j| (self.q[j] - self.mid[j]) * self.inv_half_range_sq[j] * pull);
        let r: [f64; 5] = std::array::from_fn(|i| dot_from(e[i], &jt[i], &z));
        let y = damped.solve(&r);
        for (j, zj) in z.iter().enumerate() {
            let d = (0..5).fold(0.0, |d, i| d + jt[i][j] * y[i]);
            self.q[j] += d + zj;
        }
        self.at.update(self.arm, &self.q, self.params.damping);
        self.evaluate(target)
    }
}

/// The tip pose at `q`, the task rows of its Jacobian (position, then tilt about X and Y)
/// into `jt`, and their `J·Jᵀ` into `jjt`, summed over the columns in order and mirrored:
/// written out for the fixed sizes, in place, as nalgebra's generic products and the copies
/// were a tenth of a 1 kHz plan.
fn task_rows(
    arm: &Arm,
    q: &Joints,
    jt: &mut [[f64; 6]; 5],
    jjt: &mut [[f64; 5]; 5],
) -> Isometry3<f64> {
    let pose = arm.tip_pose_and_columns(q, |j, v, w| {
        for (row, x) in jt.iter_mut().zip([v.x, v.y, v.z, w.x, w.y]) {
            row[j] = x;
        }
    });
    for i in 0..5 {
        for k in 0..=i {
            let s = (0..6).fold(0.0, |s, j| s + jt[i][j] * jt[k][j]);
            jjt[i][k] = s;
            jjt[k][i] = s;
        }
    }
    pose
}

/// The kinematics of one joint vector, as the next step needs it.
#[derive(Clone, Debug)]
struct Rows {
    pose: Isometry3<f64>,
    /// The position and tilt rows of the Jacobian (the spin about the nozzle is free), row
    /// by row.
    jt: [[f64; 6]; 5],
    /// `J·Jᵀ + λ²I` factored; `None` if it is not positive definite to rounding.
    damped: Option<Ldl5>,
    /// `√det(J·Jᵀ)`; 0 where its factor fails (singular to rounding).
    manipulability: f64,
}

impl Rows {
    /// The kinematics at `q`.
    fn new(arm: &Arm, q: &Joints, damping: f64) -> Rows {
        let mut rows = Rows {
            pose: Isometry3::identity(),
            jt: [[0.0; 6]; 5],
            damped: None,
            manipulability: 0.0,
        };
        rows.update(arm, q, damping);
        rows
    }

    /// The kinematics at `q`, in place: the IK makes them once per sample, and returned by
    /// value they were copied twice. Both factors are taken here, where `J·Jᵀ` is made: the
    /// next step solves with the damped one, the sample reports the plain one's
    /// determinant.
    #[inline(always)]
    fn update(&mut self, arm: &Arm, q: &Joints, damping: f64) {
        let mut jjt = [[0.0; 5]; 5];
        self.pose = task_rows(arm, q, &mut self.jt, &mut jjt);
        let plain = Ldl5::new(&jjt, 0.0);
        self.damped = Ldl5::new(&jjt, damping);
        self.manipulability = plain.map_or(0.0, |f| f.sqrt_det());
    }
}

/// `A = L·D·Lᵀ` for a 5×5 symmetric positive-definite `A`, `L` unit lower triangular,
/// written out for the fixed size. A factor is one chain of dependent operations, so its
/// latency is its cost: this one takes no square root and one division per column (a
/// reciprocal), and its solve none. The Cholesky factor it replaced, with a root and four
/// divisions per column, took 8% of a 1 kHz plan's time (`perf record`) for 3.5% of its
/// instructions.
#[derive(Clone, Copy, Debug)]
struct Ldl5 {
    /// Below the diagonal: `L`, row by row (its unit diagonal is not stored).
    l: [[f64; 5]; 5],
    d: [f64; 5],
    inv_d: [f64; 5],
}

impl Ldl5 {
    /// The factor of `a + shift·I` (the damping is added on the diagonal here, not to a
    /// copy of `a`); `None` if that is not positive definite (to rounding).
    #[inline(always)]
    fn new(a: &[[f64; 5]; 5], shift: f64) -> Option<Ldl5> {
        let mut f = Ldl5 {
            l: [[0.0; 5]; 5],
            d: [0.0; 5],
            inv_d: [0.0; 5],
        };
        let definite = f.column::<0>(a, shift)
            && f.column::<1>(a, shift)
            && f.column::<2>(a, shift)
            && f.column::<3>(a, shift)
            && f.column::<4>(a, shift);
        definite.then_some(f)
    }

    /// Column `J` of the factor, from those before it; `false` if its pivot is not positive.
    /// The column is a constant, so that every loop unrolls and the factor stays in
    /// registers: with loops over a varying length it went through memory, and the factor
    /// was slower than the Cholesky one.
    #[inline(always)]
    fn column<const J: usize>(&mut self, a: &[[f64; 5]; 5], shift: f64) -> bool {
        // Row J of L·D, left of the diagonal.
        let w: [f64; J] = std::array::from_fn(|k| self.l[J][k] * self.d[k]);
        let dj = dot_from(a[J][J] + shift, &self.l[J][..J], &w);
        if dj.is_nan() || dj <= 0.0 {
            return false;
        }
        let inv = 1.0 / dj;
        (self.d[J], self.inv_d[J]) = (dj, inv);
        // Indices: over `zip(a).skip(J + 1)` the loop did not unroll, and a plan took a
        // fifth longer.
        #[allow(clippy::needless_range_loop)]
        for i in J + 1..5 {
            self.l[i][J] = dot_from(a[i][J], &self.l[i][..J], &w) * inv;
        }
        true
    }

    /// `x` with `A·x = b`.
    fn solve(&self, b: &[f64; 5]) -> [f64; 5] {
        let l = &self.l;
        let mut y = [0.0; 5];
        for i in 0..5 {
            y[i] = dot_from(b[i], &l[i][..i], &y[..i]);
        }
        let mut x = [0.0; 5];
        for i in (0..5).rev() {
            x[i] = (i + 1..5).fold(y[i] * self.inv_d[i], |v, k| v - l[k][i] * x[k]);
        }
        x
    }

    /// √det A: the root of the product of `D`.
    fn sqrt_det(&self) -> f64 {
        self.d.iter().product::<f64>().sqrt()
    }
}

/// The angle between the unit vectors `axis` and `down`, from the chord between them,
/// `2·asin(|axis − down|/2)` (straight down: `|axis + z|`). The arc cosine of `−axis.z` loses half the digits of a small tilt
/// (`axis.z` is −1 to within the tilt's square), and tilts stay near a micro-radian while the IK
/// tracks.
fn tilt_from(axis: &Vector3<f64>, down: &Vector3<f64>) -> f64 {
    let x = 0.5 * (axis - down).norm();
    if x < 1e-4 {
        // asin x = x + x³/6 + 3x⁵/40 + …: the third term is below 2⁻⁵⁶·x here.
        2.0 * (x + x * x * x / 6.0)
    } else {
        2.0 * x.min(1.0).asin()
    }
}

/// `r · e_z`, the nozzle axis: the last column of `r`'s matrix, with the bits of nalgebra's
/// `r * Vector3::z()` (but perhaps the sign of a zero). Its product
/// `e + 2w(v × e) + 2v × (v × e)` is written out over the unit vector's zeros: half its
/// multiplications, twice a sample.
fn z_axis(r: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (w, x, y, z) = (r.w, r.i, r.j, r.k);
    Vector3::new(
        2.0 * (y * w + z * x),
        2.0 * (z * y - x * w),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// `start − p·q`, subtracted term by term in order.
fn dot_from(start: f64, p: &[f64], q: &[f64]) -> f64 {
    p.iter().zip(q).fold(start, |v, (x, y)| v - x * y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix5, Matrix5x6};

    fn rows(a: &Matrix5<f64>) -> [[f64; 5]; 5] {
        std::array::from_fn(|i| std::array::from_fn(|j| a[(i, j)]))
    }

    #[test]
    fn the_start_does_not_hang_on_rounding() {
        // Nozzle down, the spin about the nozzle turns J6 alone, so many spins tie on the
        // smallest margin: a nudge of a picometre must not pick another.
        let robot = crate::robot::Robot::builtin().unwrap();
        let params = IkParams {
            damping: 1e-6,
            centring_rate: 0.0,
            dt: 0.01,
        };
        let start = |p: Point3<f64>| {
            DiffIk::start(&robot.arm, robot.ik_class, &p, params).map(|ik| *ik.joints())
        };
        let mut uniform = crate::sweep(0x9e37_79b9_7f4a_7c15);
        let mut reached = 0;
        for _ in 0..50 {
            let p = Point3::new(0.2 * uniform(), 0.4 + 0.3 * uniform(), -0.1 * uniform());
            let (Ok(q), Ok(nudged)) = (start(p), start(p + Vector3::repeat(1e-12))) else {
                continue;
            };
            reached += 1;
            assert!((q - nudged).amax() < 1e-9, "{p}: {q} vs {nudged}");
            // And of the tied spins, the one that leaves J6 most room.
            assert!(q[5].abs() <= std::f64::consts::PI / 72.0 + 1e-9, "{p}: {q}");
        }
        assert!(reached > 30, "{reached} of 50 reached");
    }

    #[test]
    fn the_written_out_task_rows_match_nalgebras_product() {
        // Against the public Jacobian: the rows taken bit for bit, their Gram matrix by
        // nalgebra's product.
        let robot = crate::robot::Robot::builtin().unwrap();
        let arm = &robot.arm;
        let mut uniform = crate::sweep(0x2545_f491_4f6c_dd1d);
        for _ in 0..100 {
            let q = Joints::from_fn(|i, _| {
                arm.lower()[i] + (arm.upper()[i] - arm.lower()[i]) * uniform()
            });
            let (mut jt, mut jjt) = ([[0.0; 6]; 5], [[0.0; 5]; 5]);
            let pose = task_rows(arm, &q, &mut jt, &mut jjt);
            let (tip, jacobian) = arm.tip_pose_and_jacobian(&q);
            assert_eq!(pose, tip);
            let theirs = jacobian.fixed_rows::<5>(0).into_owned();
            let gram = theirs * theirs.transpose();
            for i in 0..5 {
                for j in 0..6 {
                    assert_eq!(jt[i][j], theirs[(i, j)]);
                }
                for k in 0..5 {
                    assert!((jjt[i][k] - gram[(i, k)]).abs() < 1e-15, "{i} {k}");
                }
            }
        }
    }

    #[test]
    fn the_nozzle_axis_is_the_rotated_vectors_bits() {
        // Against nalgebra's product: random rotations, and turns about one axis, whose
        // parts are exact zeros. Zeros compare equal whatever their sign.
        let mut uniform = crate::sweep(0x7c15_9e37_79b9_4f6c);
        let turns = (0..3).flat_map(|k| {
            [-2.5, -0.3, 0.0, 0.7, 3.1]
                .map(|a| UnitQuaternion::from_axis_angle(&Vector3::ith_axis(k), a))
        });
        let random = (0..2000).map(|_| {
            UnitQuaternion::from_scaled_axis(Vector3::from_fn(|_, _| 8.0 * uniform() - 4.0))
        });
        for r in turns.chain(random) {
            assert_eq!(z_axis(&r), r * Vector3::z(), "{r:?}");
        }
    }

    #[test]
    fn the_tilt_from_down_is_the_angle_between_the_axes() {
        // Against the angle of a known rotation away from straight down, about a horizontal
        // axis, and against the arc cosine where that is well conditioned.
        let mut uniform = crate::sweep(0x5851_f42d_4c95_7f2d);
        for k in 0..2_000 {
            let tilt = match k % 4 {
                0 => 1e-9 * uniform(),
                1 => 1e-6 * uniform(),
                2 => 2e-4 * uniform(),
                _ => 3.0 * uniform(),
            };
            let heading = std::f64::consts::TAU * uniform();
            let about = Vector3::new(heading.cos(), heading.sin(), 0.0);
            let turn = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(about), tilt);
            let axis = turn * -Vector3::z();
            let got = tilt_from(&axis, &-Vector3::z());
            let tolerance = if tilt < 1e-3 { 1e-15 * tilt } else { 1e-14 };
            assert!((got - tilt).abs() <= tolerance, "{tilt:e}: {got:e}");
            if tilt > 0.1 {
                assert!((got - (-axis.z).acos()).abs() < 1e-14, "{tilt}");
            }
        }
        assert_eq!(tilt_from(&-Vector3::z(), &-Vector3::z()), 0.0);
        assert_eq!(
            tilt_from(&Vector3::z(), &-Vector3::z()),
            std::f64::consts::PI
        );
    }

    #[test]
    fn the_written_out_ldl_factor_matches_nalgebras_cholesky() {
        // A fixed pseudo-random sweep of SPD matrices M·Mᵀ + εI, against nalgebra's generic
        // Cholesky factor (L·√D), its determinant (by LU) and the residual of the solve.
        let mut uniform = crate::sweep(0x853c_49e6_748f_ea9b);
        let mut next = || uniform() - 0.5;
        for k in 0..300 {
            let m = Matrix5x6::from_fn(|_, _| next());
            let eps = [1e-6, 1e-2, 1.0][k % 3];
            let a = m * m.transpose() + Matrix5::identity() * eps;
            let ours = Ldl5::new(&rows(&a), 0.0).expect("positive definite");
            let theirs = a.cholesky().unwrap();
            let l = theirs.l();
            for j in 0..5 {
                let root = ours.d[j].sqrt();
                assert!((root - l[(j, j)]).abs() < 1e-12 * l[(j, j)], "{k}: d[{j}]");
                assert_eq!(ours.inv_d[j], 1.0 / ours.d[j]);
                for i in j + 1..5 {
                    let ours = ours.l[i][j] * root;
                    assert!((ours - l[(i, j)]).abs() < 1e-12 * (1.0 + l[(i, j)].abs()));
                }
            }
            let det = a.determinant();
            assert!((ours.sqrt_det() - det.sqrt()).abs() <= 1e-9 * det.sqrt());
            let b = Vector5::from_fn(|_, _| next());
            let r = a * Vector5::from(ours.solve(&b.into())) - b;
            assert!(r.norm() < 1e-9 * b.norm() / eps.min(1.0), "{r}");
        }
        let mut not = Matrix5::identity();
        not[(2, 2)] = -1.0;
        assert!(Ldl5::new(&rows(&not), 0.0).is_none());
        assert!(Ldl5::new(&rows(&(Matrix5::identity() * f64::NAN)), 0.0).is_none());
        // The shift is the damping on the diagonal: it makes the indefinite one definite.
        let shifted = Ldl5::new(&rows(&not), 1.5).expect("positive definite");
        assert!((shifted.sqrt_det() - 0.5f64.sqrt() * 2.5f64.powi(2)).abs() < 1e-14);
    }
}
