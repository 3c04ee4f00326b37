//! One closed-loop run, step by step: camera, filter, controller, arm, plant.

use std::collections::VecDeque;

use nalgebra::{Matrix3, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::camera::{Camera, Detection};
use super::compensation::{ArmCheck, ArmMetrics, ArmModel, Compensator};
use super::estimator::{Filter, FilterParams, PoseAt};
use super::evaluate::{MpcMetrics, RunFacts, SurveyMetrics, evaluate};
use super::mpc::Mpc;
use super::plant::{Base, Shake};
use super::reference::Reference;
use super::{DelayCompensation, Marker, SimConfig, SimError, SimOutcome, SimSample};
use crate::kinematics::BasePose;

/// Markers measured per camera frame (beyond, the rest of the layout's order is ignored).
const MAX_SEEN: usize = 16;

/// A camera frame's measurements, waiting out the processing delay.
#[derive(Clone, Copy)]
struct Pending {
    capture: usize,
    /// The camera deflection the filter expects at capture (m, one sigma).
    shake: f64,
    /// The filter's copy of the pose at capture (`Update`), if a slot was free.
    slot: Option<usize>,
    count: usize,
    seen: [(usize, Detection); MAX_SEEN],
}

#[inline]
fn normal3(rng: &mut ChaCha8Rng, sigma: &[f64; 3]) -> Vector3<f64> {
    Vector3::from_fn(|a, _| {
        let g: f64 = rng.sample(StandardNormal);
        g * sigma[a]
    })
}

/// The state of one run.
pub(super) struct Run<'a> {
    cfg: &'a SimConfig,
    rf: &'a Reference,
    markers: &'a [Marker],
    true_markers: Vec<Marker>,
    survey_error: Vec<Vector3<f64>>,
    rng: ChaCha8Rng,
    camera: Camera,
    mpc: Mpc,
    base: Base,
    filter: Filter,
    pending: VecDeque<Pending>,
    /// `sum_u[k] = Δ Σ_{j<k} u_j` (world frame), for the paper's propagation.
    sum_u: Vec<Vector3<f64>>,
    cam_shake: Shake,
    noz_shake: Shake,
    compensator: Compensator,
    arm: Option<ArmCheck<'a>>,
    /// The filter's view of the camera shake: the estimated world velocity at the last step
    /// and the envelope of the camera point's acceleration beyond the threshold.
    shake_model: (Vector3<f64>, f64),
    u_prev: Vector3<f64>,
    ramp: (Vector3<f64>, Vector3<f64>),
    samples: Vec<SimSample>,
    blind: Vec<(f64, f64)>,
    blind_since: Option<f64>,
    mpc_m: MpcMetrics,
    dt: f64,
    delay_steps: usize,
    frame_ratio: f64,
}

impl<'a> Run<'a> {
    pub(super) fn new(
        rf: &'a Reference,
        markers: &'a [Marker],
        cfg: &'a SimConfig,
        arm: Option<ArmModel<'a>>,
    ) -> Result<Self, SimError> {
        let dt = cfg.dt();
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        // The true marker poses differ from the surveyed ones, once per run.
        let survey_error: Vec<Vector3<f64>> = markers
            .iter()
            .map(|_| normal3(&mut rng, &cfg.marker_pose_sigma))
            .collect();
        let true_markers = markers
            .iter()
            .zip(&survey_error)
            .map(|(m, e)| Marker {
                id: m.id,
                x: m.x + e.x,
                y: m.y + e.y,
                theta: m.theta + e.z,
            })
            .collect();
        let mpc = Mpc::new(
            cfg.horizon,
            dt * cfg.mpc_step as f64,
            cfg.mpc_q,
            cfg.mpc_r,
            cfg.max_velocity,
            cfg.max_acceleration,
        )?;
        let start = rf.pose[0];
        let truth = BasePose::from_vector(&(start + Vector3::from(cfg.initial_pose_error)));
        let delay_steps = (cfg.delay / dt).round() as usize;
        let frame_ratio = cfg.camera_rate_hz / cfg.control_rate_hz;
        let filter = Filter::new(start, markers.len(), filter_params(cfg, delay_steps));
        let steps = rf.t.len();
        Ok(Self {
            cfg,
            rf,
            markers,
            true_markers,
            survey_error,
            rng,
            camera: Camera::new(cfg),
            mpc,
            base: Base {
                pose: truth,
                vel_body: Vector3::zeros(),
                odom: truth,
            },
            filter,
            pending: VecDeque::with_capacity(delay_steps + 2),
            sum_u: {
                let mut v = Vec::with_capacity(steps + 1);
                v.push(Vector3::zeros());
                v
            },
            cam_shake: Shake::default(),
            noz_shake: Shake::default(),
            compensator: Compensator::new(
                cfg.compensation_bandwidth_hz,
                cfg.compensation_max_rate,
                cfg.compensation_max_acceleration,
                cfg.compensation_max_offset,
            ),
            arm: arm.filter(|_| rf.arm.is_some()).map(ArmCheck::new),
            shake_model: (Vector3::zeros(), 0.0),
            u_prev: Vector3::zeros(),
            ramp: (Vector3::zeros(), Vector3::zeros()),
            samples: Vec::with_capacity(steps),
            blind: Vec::new(),
            blind_since: None,
            mpc_m: MpcMetrics::default(),
            dt,
            delay_steps,
            frame_ratio,
        })
    }

    /// Runs every step and evaluates the run.
    pub(super) fn execute(
        mut self,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<SimOutcome, SimError> {
        let steps = self.rf.t.len();
        for k in 0..steps {
            self.step(k);
            progress(k + 1, steps);
        }
        if let Some(s) = self.blind_since {
            self.blind.push((s, self.rf.t[steps - 1]));
        }
        self.mpc_m.qp_failures = self.mpc.failures;
        self.mpc_m.qp_max_violation = self.mpc.max_violation;
        let facts = RunFacts {
            markers: self.markers.len(),
            mpc: self.mpc_m,
            blind: &self.blind,
            law: self.compensator.stats,
            arm: self
                .arm
                .as_ref()
                .map_or(ArmMetrics::default(), |a| a.metrics),
            survey: self.survey(),
        };
        let metrics = evaluate(&self.samples, self.cfg, facts);
        Ok(SimOutcome {
            samples: self.samples,
            metrics,
            blind_stretches: self.blind,
        })
    }

    fn step(&mut self, k: usize) {
        let visible = self.observe(k);
        self.fuse(k);
        let u = self.control(k);
        // The base controller turns the world-frame command into its body frame with the
        // estimated heading; the filter predicts with the same body command.
        let body = BasePose::from_vector(&self.filter.pose()).unrotate(&u.xy());
        let u_b = Vector3::new(body.x, body.y, u.z);
        let raw = self.deposit(k, visible, &u);
        self.plant(&u_b, &raw);
        self.filter.predict(&u_b, self.dt);
        self.expect_shake();
        self.sum_u.push(self.sum_u[k] + u * self.dt);
        self.u_prev = u;
    }

    /// The markers in view now; on camera frames, their measurements join the queue.
    fn observe(&mut self, k: usize) -> u32 {
        let frame = k == 0
            || (k as f64 * self.frame_ratio).floor() > ((k - 1) as f64 * self.frame_ratio).floor();
        let cam_xy = self.camera.world_xy(&self.base.pose, &self.cam_shake.d);
        let empty = Detection {
            z: Vector3::zeros(),
            unit_cov: Matrix3::zeros(),
        };
        let mut frame_seen = Pending {
            capture: k,
            shake: self.cfg.ekf_camera_shake_gain * self.shake_model.1,
            slot: None,
            count: 0,
            seen: [(0, empty); MAX_SEEN],
        };
        let mut visible = 0u32;
        let size = self.cfg.marker_size;
        for (i, m) in self.true_markers.iter().enumerate() {
            if !self.camera.sees(&self.base.pose, &cam_xy, m, size) {
                continue;
            }
            visible += 1;
            if frame && frame_seen.count < MAX_SEEN {
                let d = self.camera.detect(
                    &self.base.pose,
                    &cam_xy,
                    m,
                    size,
                    self.cfg.corner_sigma,
                    &mut self.rng,
                );
                frame_seen.seen[frame_seen.count] = (i, d);
                frame_seen.count += 1;
            }
        }
        let t = self.rf.t[k];
        match (visible, self.blind_since) {
            (0, None) => self.blind_since = Some(t),
            (v, Some(s)) if v > 0 => {
                self.blind.push((s, t));
                self.blind_since = None;
            }
            _ => {}
        }
        if frame_seen.count > 0 {
            if self.cfg.delay_compensation == DelayCompensation::Update {
                frame_seen.slot = self.filter.clone_pose();
            }
            self.pending.push_back(frame_seen);
        }
        visible
    }

    /// Fuses the frames whose delay has elapsed.
    fn fuse(&mut self, k: usize) {
        let var = self.cfg.ekf_corner_sigma.powi(2);
        while self
            .pending
            .front()
            .is_some_and(|p| p.capture + self.delay_steps <= k)
        {
            let Some(p) = self.pending.pop_front() else {
                break;
            };
            let at = match (p.slot, self.cfg.delay_compensation) {
                (Some(slot), _) => PoseAt::Clone(slot),
                (None, DelayCompensation::None) => PoseAt::Shifted(Vector3::zeros()),
                (None, _) => PoseAt::Shifted(self.sum_u[k] - self.sum_u[p.capture]),
            };
            let mut shake = Matrix3::zeros();
            shake[(0, 0)] = p.shake * p.shake;
            shake[(1, 1)] = p.shake * p.shake;
            for (i, d) in &p.seen[..p.count] {
                let m = &self.markers[*i];
                let surveyed = Vector3::new(m.x, m.y, m.theta);
                self.filter
                    .update(&d.z, &(d.unit_cov * var + shake), *i, &surveyed, at);
            }
            if let Some(slot) = p.slot {
                self.filter.release(slot);
            }
        }
    }

    /// A QP every MPC step, a linear ramp to its first move in between.
    fn control(&mut self, k: usize) -> Vector3<f64> {
        let (rf, cfg) = (self.rf, self.cfg);
        let last = rf.t.len() - 1;
        let m_step = cfg.mpc_step;
        let phase = k % m_step;
        if phase == 0 {
            let from = self.ramp.1;
            let to = self.mpc.control(
                &self.filter.pose(),
                |j| rf.pose[(k + j * m_step).min(last)],
                |i| {
                    let j = k + i * m_step;
                    if cfg.mpc_feedforward && j <= last {
                        rf.vel[j]
                    } else {
                        Vector3::zeros()
                    }
                },
                &from,
            );
            self.ramp = (from, to);
        }
        let (from, to) = self.ramp;
        let u = from + (to - from) * ((phase + 1) as f64 / m_step as f64);
        for a in 0..3 {
            let m = &mut self.mpc_m;
            m.max_velocity[a] = m.max_velocity[a].max(u[a].abs());
            m.max_acceleration[a] =
                m.max_acceleration[a].max((u[a] - self.u_prev[a]).abs() / self.dt);
        }
        u
    }

    /// The arm: the planned nozzle held in the base frame, and the same plus the correction;
    /// records the step. Returns the uncompensated nozzle (its shake is driven by it).
    fn deposit(&mut self, k: usize, visible: u32, u: &Vector3<f64>) -> Vector2<f64> {
        let rf = self.rf;
        let np = rf.nozzle[k];
        let np2 = np.xy();
        let planned = BasePose::from_vector(&rf.pose[k]);
        let estimate = BasePose::from_vector(&self.filter.pose());
        let held = planned.inverse_transform_point(&np2);
        let target = estimate.inverse_transform_point(&np2) - held;
        let rate = self.target_rate(k, &estimate, &planned);
        let correction = self.compensator.step(&target, &rate, self.dt);
        if let (Some(check), Some(arm)) = (self.arm.as_mut(), rf.arm.as_ref()) {
            let (q, qd) = arm[k];
            check.step(rf.t[k], &q, &qd, &correction, self.dt);
        }
        let truth = &self.base.pose;
        let raw = truth.transform_point(&held) + self.noz_shake.d;
        let comp = truth.transform_point(&(held + correction)) + self.noz_shake.d;
        let (dep, alt) = if self.cfg.compensate {
            (comp, raw)
        } else {
            (raw, comp)
        };
        self.samples.push(SimSample {
            t: rf.t[k],
            layer: rf.layer[k],
            lap: rf.lap[k],
            extruding: rf.extruding[k],
            visible,
            planned: rf.pose[k].into(),
            truth: truth.to_array(),
            estimate: self.filter.pose().into(),
            odometry: self.base.odom.to_array(),
            command: (*u).into(),
            nozzle_planned: np.into(),
            nozzle_deposited: [dep.x, dep.y, np.z],
            nozzle_alternative: [alt.x, alt.y, np.z],
            correction: correction.into(),
        });
        raw
    }

    /// How fast the target moves, from the estimated motion (the filter's velocity, which
    /// marker updates barely move) and the plan's: d/dt [R(θ)ᵀ (n − p)] = −θ̇ J R(θ)ᵀ (n − p)
    /// + R(θ)ᵀ (ṅ − ṗ), J the quarter turn, for the estimated and the planned base.
    fn target_rate(&self, k: usize, estimate: &BasePose, planned: &BasePose) -> Vector2<f64> {
        let rf = self.rf;
        let last = rf.t.len() - 1;
        let (a, b) = (k.saturating_sub(1), (k + 1).min(last));
        let n_dot = if b > a {
            (rf.nozzle[b].xy() - rf.nozzle[a].xy()) / ((b - a) as f64 * self.dt)
        } else {
            Vector2::zeros()
        };
        let n = rf.nozzle[k].xy();
        let d = |pose: &BasePose, v_world: Vector2<f64>, omega: f64| {
            let f = pose.inverse_transform_point(&n);
            Vector2::new(f.y, -f.x) * omega + pose.unrotate(&(n_dot - v_world))
        };
        let v = self.filter.velocity();
        let v_est = estimate.rotate(&v.xy());
        d(estimate, v_est, v.z) - d(planned, rf.vel[k].xy(), rf.vel[k].z)
    }

    /// The base takes the body-frame command `cmd`, loses some to slip, follows through its
    /// lag; camera and nozzle shake.
    fn plant(&mut self, cmd: &Vector3<f64>, raw_nozzle: &Vector2<f64>) {
        let cfg = self.cfg;
        let dt = self.dt;
        let target = cmd * (1.0 - cfg.slip) + normal3(&mut self.rng, &cfg.velocity_noise_sigma);
        let v0 = self.base.vel_world();
        self.base.step(
            &target,
            cfg.lag_time_constant,
            dt,
            cfg.odometry_scale_error,
            cfg.odometry_heading_drift,
        );
        let v1 = self.base.vel_world();
        // Rigid-body acceleration of the camera and nozzle points: a + α×r − ω²r.
        let acc = (v1.xy() - v0.xy()) / dt;
        let alpha = (v1.z - v0.z) / dt;
        let point_acc = |r: Vector2<f64>| acc + Vector2::new(-r.y, r.x) * alpha - r * (v1.z * v1.z);
        let cam_b = Vector2::new(cfg.camera_position[0], cfg.camera_position[1]);
        let pose = &self.base.pose;
        let r_cam = pose.rotate(&cam_b);
        let r_noz = raw_nozzle - Vector2::new(pose.x, pose.y);
        let omega = std::f64::consts::TAU * cfg.vibration_frequency_hz;
        let (zeta, thr) = (cfg.vibration_damping, cfg.vibration_accel_threshold);
        self.cam_shake.step(
            &point_acc(r_cam),
            cfg.vibration_gain_camera,
            omega,
            zeta,
            thr,
            dt,
        );
        self.noz_shake.step(
            &point_acc(r_noz),
            cfg.vibration_gain_nozzle,
            omega,
            zeta,
            thr,
            dt,
        );
    }

    /// The envelope of the camera point's acceleration beyond the mount's threshold, from the
    /// filter's own motion estimate: it rises with the acceleration and decays as the mount's
    /// ringing does (e^{−ζωt}).
    fn expect_shake(&mut self) {
        let cfg = self.cfg;
        let pose = BasePose::from_vector(&self.filter.pose());
        let v = self.filter.velocity();
        let vw = pose.rotate(&v.xy());
        let v1 = Vector3::new(vw.x, vw.y, v.z);
        let v0 = self.shake_model.0;
        let acc = (v1.xy() - v0.xy()) / self.dt;
        let alpha = (v1.z - v0.z) / self.dt;
        let r = pose.rotate(&Vector2::new(
            cfg.camera_position[0],
            cfg.camera_position[1],
        ));
        let a = (acc + Vector2::new(-r.y, r.x) * alpha - r * (v1.z * v1.z)).norm();
        let excess = (a - cfg.vibration_accel_threshold).max(0.0);
        let omega = std::f64::consts::TAU * cfg.vibration_frequency_hz;
        let decay = (-cfg.vibration_damping * omega * self.dt).exp();
        self.shake_model = (v1, excess.max(self.shake_model.1 * decay));
    }

    /// The markers' survey errors and what the filter's final estimate leaves of them.
    fn survey(&self) -> SurveyMetrics {
        let n = self.survey_error.len().max(1) as f64;
        let mut error = [0.0; 3];
        let mut residual = [0.0; 3];
        for (i, e) in self.survey_error.iter().enumerate() {
            let r = e - self.filter.marker_bias(i);
            for a in 0..3 {
                error[a] += e[a] * e[a];
                residual[a] += r[a] * r[a];
            }
        }
        SurveyMetrics {
            estimated: self.cfg.ekf_marker_sigma.iter().any(|s| *s > 0.0),
            error_rms: error.map(|v| (v / n).sqrt()),
            residual_rms: residual.map(|v| (v / n).sqrt()),
        }
    }
}

/// The filter's settings from the simulation's.
fn filter_params(cfg: &SimConfig, delay_steps: usize) -> FilterParams {
    let tau = cfg.filter_lag();
    let alpha = if tau > 0.0 {
        1.0 - (-cfg.dt() / tau).exp()
    } else {
        1.0
    };
    // Images in flight at once: one per camera frame over the delay, and one more.
    let frames = (delay_steps as f64 * cfg.camera_rate_hz / cfg.control_rate_hz).ceil() as usize;
    FilterParams {
        alpha,
        q_pose: cfg.ekf_process_sigma,
        q_vel: cfg.ekf_velocity_sigma,
        q_scale: cfg.ekf_scale_process_sigma,
        scale_sigma: cfg.ekf_scale_sigma,
        marker_sigma: cfg
            .ekf_marker_sigma
            .iter()
            .any(|s| *s > 0.0)
            .then_some(cfg.ekf_marker_sigma),
        initial_sigma: cfg.ekf_initial_sigma,
        slots: if cfg.delay_compensation == DelayCompensation::Update {
            frames + 2
        } else {
            0
        },
    }
}
