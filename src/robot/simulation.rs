//! Simulation settings: every field has a default so that a `[simulation]` table (or no table
//! at all) yields a runnable configuration.

use serde::{Deserialize, Serialize};

/// A simulation setting out of its range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("simulation setting `{field}` {reason}")]
pub struct InvalidSetting {
    /// The offending field.
    pub field: &'static str,
    /// Why it is refused.
    pub reason: &'static str,
}

/// How the filter uses a marker measurement that arrives `delay` after its image was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DelayCompensation {
    /// As if it had been taken now.
    None,
    /// The paper's: the implied pose is moved on by the commands sent meanwhile,
    /// x^p = x^e + Δ Σ u, and fused as if taken now.
    Propagate,
    /// Fused against the pose at the instant the image was taken (a copy of the state kept
    /// until the measurement arrives), so the correction reaches the present through the
    /// filter's own motion model and covariance.
    Update,
}

/// The part of the base a planned marker must not lie under.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KeepOut {
    /// The whole footprint: nothing of the base passes over a marker.
    Footprint,
    /// The wheels: the chassis may pass over a flat marker (its ground clearance), a wheel
    /// may not roll on one.
    Wheels,
}

/// Everything the execution simulator can be told. SI units (m, rad, s) throughout.
///
/// Sigmas are standard deviations of zero-mean Gaussian noise. Per-axis triples are
/// `[x, y, theta]` in the world frame unless the field says otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Control (and simulation) rate in Hz; Δ = 1 / rate. The plan is resampled onto this grid.
    pub control_rate_hz: f64,
    /// MPC horizon N in prediction steps.
    pub horizon: usize,
    /// Control periods per MPC step: the QP is solved every Δ_m = mpc_step·Δ and predicts in
    /// steps of Δ_m (1 is the paper's Δ_m = Δ); the command ramps linearly in between.
    pub mpc_step: usize,
    /// Diagonal of the MPC state-error weight Q^c (x, y, theta).
    pub mpc_q: [f64; 3],
    /// Diagonal of the MPC input weight R^c (vx, vy, omega).
    pub mpc_r: [f64; 3],
    /// Penalise `u − u^d` (planned base velocity) instead of `u` (the paper's `u^d = 0`).
    pub mpc_feedforward: bool,
    /// Velocity limits |vx|, |vy| (m/s) and |omega| (rad/s), world frame, per axis.
    pub max_velocity: [f64; 3],
    /// Acceleration limits (m/s², m/s², rad/s²) on the change of command between steps.
    pub max_acceleration: [f64; 3],
    /// Camera optical centre in the base frame (m); z is the height above the floor.
    pub camera_position: [f64; 3],
    /// Camera yaw in the base frame (rad); π looks backwards.
    pub camera_yaw: f64,
    /// Camera pitch below the horizontal (rad); positive looks down.
    pub camera_pitch: f64,
    /// Full horizontal and vertical field of view (rad).
    pub camera_fov: [f64; 2],
    /// Minimum and maximum distance from the camera at which a marker corner is detected (m).
    pub camera_range: [f64; 2],
    /// Camera frame rate (Hz): measurements are taken only on camera frames.
    pub camera_rate_hz: f64,
    /// Image width and height (px): with the field of view, the focal lengths.
    pub camera_resolution: [f64; 2],
    /// Side of the square markers (m).
    pub marker_size: f64,
    /// Auto-placed markers must fit inside the view with this margin on each side (m).
    pub auto_marker_margin: f64,
    /// Noise of each detected marker corner in the image, per pixel coordinate (px).
    pub corner_sigma: f64,
    /// Error of the true marker poses against the surveyed ones, drawn once per marker.
    pub marker_pose_sigma: [f64; 3],
    /// Image-processing delay (s): a measurement taken at t arrives at t + delay.
    pub delay: f64,
    /// How the filter treats a measurement that arrives `delay` after its image was taken.
    pub delay_compensation: DelayCompensation,
    /// Filter: random walk of the pose per control step, beyond its velocity model (m, m, rad).
    pub ekf_process_sigma: [f64; 3],
    /// Filter: random walk of the base's body velocity per control step (m/s, m/s, rad/s).
    pub ekf_velocity_sigma: [f64; 3],
    /// Filter: prior sigma of the fraction of each commanded body velocity the base delivers
    /// (estimated about 1); 0 takes the commands as delivered exactly, as the paper does.
    pub ekf_scale_sigma: f64,
    /// Filter: random walk of that fraction per control step.
    pub ekf_scale_process_sigma: f64,
    /// Filter: time constant of the base's velocity response it assumes (s); absent, the
    /// plant's `lag_time_constant` (an identified base). 0: the base follows the command at
    /// once, as the paper's prediction `x + Δu` assumes.
    pub ekf_lag_time_constant: Option<f64>,
    /// Filter: prior sigma of each marker's survey error (m, m, rad), estimated as a bias
    /// state per marker; all zero takes the surveyed poses as exact, as the paper does.
    pub ekf_marker_sigma: [f64; 3],
    /// Filter: corner noise it assumes (px).
    pub ekf_corner_sigma: f64,
    /// Filter: the camera mount's deflection per m/s² of acceleration beyond the threshold it
    /// assumes (m per m/s²). It widens a measurement's position covariance by the deflection
    /// the estimated motion would cause, with the mount's ringing (`vibration_frequency_hz`,
    /// `vibration_damping`, `vibration_accel_threshold`, the identified mount) decaying it.
    pub ekf_camera_shake_gain: f64,
    /// Initial EKF covariance sigma (m, m, rad).
    pub ekf_initial_sigma: [f64; 3],
    /// True start pose minus planned start pose (m, m, rad); the estimate starts at the plan.
    pub initial_pose_error: [f64; 3],
    /// Time constant of the base's first-order velocity lag (s); 0 means none.
    pub lag_time_constant: f64,
    /// Fraction of the commanded body velocity lost to wheel slip (0.02 = 2 % short).
    pub slip: f64,
    /// White velocity noise on the executed body velocity (m/s, m/s, rad/s).
    pub velocity_noise_sigma: [f64; 3],
    /// Odometry scale error (fraction) on the measured wheel velocities.
    pub odometry_scale_error: f64,
    /// Odometry heading drift rate (rad/s).
    pub odometry_heading_drift: f64,
    /// Static camera deflection per unit acceleration beyond the threshold (m per m/s²).
    pub vibration_gain_camera: f64,
    /// Static nozzle deflection per unit acceleration beyond the threshold (m per m/s²).
    pub vibration_gain_nozzle: f64,
    /// Natural frequency of the camera/nozzle shake (Hz).
    pub vibration_frequency_hz: f64,
    /// Damping ratio of the shake.
    pub vibration_damping: f64,
    /// Accelerations below this (m/s²) excite no shake.
    pub vibration_accel_threshold: f64,
    /// Seed of the single random stream (ChaCha8): same inputs and seed, same outputs.
    pub seed: u64,
    /// Repeat layer 0 this many times (1 = run the plan as given).
    pub laps: u32,
    /// The arm corrects the nozzle for the estimated base error.
    pub compensate: bool,
    /// Bandwidth of the arm's correction (Hz): a critically damped second-order filter of the
    /// estimated base error at the nozzle.
    pub compensation_bandwidth_hz: f64,
    /// Largest speed of the correction against the base (m/s).
    pub compensation_max_rate: f64,
    /// Largest acceleration of the correction (m/s²).
    pub compensation_max_acceleration: f64,
    /// Largest correction (m), horizontal.
    pub compensation_max_offset: f64,
    /// Planned marker layouts keep each marker this far from the printed bead's edge and from
    /// the part of the base `marker_keep_out` names, anywhere along the plan (m).
    pub marker_clearance: f64,
    /// What of the base a planned marker must keep clear of along the plan.
    pub marker_keep_out: KeepOut,
    /// Wheel centres in the base frame (m), for `marker_keep_out = "wheels"`.
    pub wheel_centres: Vec<[f64; 2]>,
    /// Wheel contact box: length along base x (the diameter) and width (m).
    pub wheel_size: [f64; 2],
    /// Straight base-path runs shorter than this (m) are not used for precision.
    pub min_segment_length: f64,
    /// Offset between consecutive layers beyond which the wall may collapse (m).
    pub collapse_threshold: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            control_rate_hz: 100.0,
            horizon: 20,
            mpc_step: 5,
            mpc_q: [100.0, 100.0, 100.0],
            mpc_r: [4.0, 4.0, 10.0],
            mpc_feedforward: true,
            max_velocity: [1.1, 1.1, 2.0],
            max_acceleration: [1.0, 1.0, 1.0],
            camera_position: [-0.50, 0.0, 0.40],
            camera_yaw: std::f64::consts::PI,
            camera_pitch: 45f64.to_radians(),
            camera_fov: [84.1f64.to_radians(), 53.8f64.to_radians()],
            camera_range: [0.3, 2.5],
            camera_rate_hz: 30.0,
            camera_resolution: [1920.0, 1080.0],
            marker_size: 0.12,
            auto_marker_margin: 0.05,
            corner_sigma: 0.5,
            marker_pose_sigma: [0.001, 0.001, 0.001],
            delay: 0.05,
            delay_compensation: DelayCompensation::Update,
            ekf_process_sigma: [0.00001, 0.00001, 0.00001],
            ekf_velocity_sigma: [0.0005, 0.0005, 0.001],
            ekf_scale_sigma: 0.05,
            ekf_scale_process_sigma: 1e-5,
            ekf_lag_time_constant: None,
            ekf_marker_sigma: [0.001, 0.001, 0.001],
            ekf_corner_sigma: 0.5,
            ekf_camera_shake_gain: 0.002,
            ekf_initial_sigma: [0.01, 0.01, 0.01],
            initial_pose_error: [0.0, 0.0, 0.0],
            lag_time_constant: 0.05,
            slip: 0.02,
            velocity_noise_sigma: [0.002, 0.002, 0.004],
            odometry_scale_error: 0.01,
            odometry_heading_drift: 0.001,
            vibration_gain_camera: 0.002,
            vibration_gain_nozzle: 0.001,
            vibration_frequency_hz: 8.0,
            vibration_damping: 0.1,
            vibration_accel_threshold: 0.2,
            seed: 0,
            laps: 1,
            compensate: false,
            compensation_bandwidth_hz: 5.0,
            compensation_max_rate: 0.05,
            compensation_max_acceleration: 1.0,
            compensation_max_offset: 0.02,
            marker_clearance: 0.05,
            marker_keep_out: KeepOut::Wheels,
            wheel_centres: vec![
                [0.319, 0.2755],
                [0.319, -0.2755],
                [-0.319, 0.2755],
                [-0.319, -0.2755],
            ],
            wheel_size: [0.1518, 0.079],
            min_segment_length: 0.2,
            collapse_threshold: 0.01,
        }
    }
}

fn bad(field: &'static str, reason: &'static str) -> InvalidSetting {
    InvalidSetting { field, reason }
}

fn finite_nonneg(field: &'static str, v: &[f64]) -> Result<(), InvalidSetting> {
    if v.iter().all(|x| x.is_finite() && *x >= 0.0) {
        Ok(())
    } else {
        Err(bad(field, "must be finite and non-negative"))
    }
}

fn finite_pos(field: &'static str, v: &[f64]) -> Result<(), InvalidSetting> {
    if v.iter().all(|x| x.is_finite() && *x > 0.0) {
        Ok(())
    } else {
        Err(bad(field, "must be finite and positive"))
    }
}

impl SimConfig {
    /// Control step Δ (s).
    pub fn dt(&self) -> f64 {
        1.0 / self.control_rate_hz
    }

    /// Rejects settings the models cannot run with, naming the field.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        self.validate_control()?;
        self.validate_camera()?;
        self.validate_plant()?;
        self.validate_filter()?;
        self.validate_run()
    }

    /// The effective lag time constant the filter assumes (s).
    pub fn filter_lag(&self) -> f64 {
        self.ekf_lag_time_constant.unwrap_or(self.lag_time_constant)
    }

    fn validate_control(&self) -> Result<(), InvalidSetting> {
        finite_pos("control_rate_hz", &[self.control_rate_hz])?;
        if !(1..=200).contains(&self.horizon) {
            return Err(bad("horizon", "must be between 1 and 200 steps"));
        }
        if !(1..=100).contains(&self.mpc_step) {
            return Err(bad("mpc_step", "must be between 1 and 100 control periods"));
        }
        finite_pos("mpc_q", &self.mpc_q)?;
        finite_pos("mpc_r", &self.mpc_r)?;
        finite_pos("max_velocity", &self.max_velocity)?;
        finite_pos("max_acceleration", &self.max_acceleration)
    }

    fn validate_camera(&self) -> Result<(), InvalidSetting> {
        if !self.camera_position.iter().all(|x| x.is_finite()) || self.camera_position[2] <= 0.0 {
            return Err(bad(
                "camera_position",
                "must be finite with z > 0 (above the floor)",
            ));
        }
        if !self.camera_yaw.is_finite() {
            return Err(bad("camera_yaw", "must be finite"));
        }
        if !(self.camera_pitch.is_finite() && self.camera_pitch.abs() < std::f64::consts::FRAC_PI_2)
        {
            return Err(bad(
                "camera_pitch",
                "must lie strictly between -90° and 90°",
            ));
        }
        if !self
            .camera_fov
            .iter()
            .all(|f| f.is_finite() && *f > 0.0 && *f < std::f64::consts::PI)
        {
            return Err(bad(
                "camera_fov",
                "each angle must lie strictly between 0 and 180°",
            ));
        }
        finite_nonneg("camera_range", &self.camera_range)?;
        if self.camera_range[0] >= self.camera_range[1] {
            return Err(bad("camera_range", "minimum must be below maximum"));
        }
        finite_pos("camera_rate_hz", &[self.camera_rate_hz])?;
        if !self
            .camera_resolution
            .iter()
            .all(|r| r.is_finite() && *r >= 1.0)
        {
            return Err(bad("camera_resolution", "must be at least 1 px each way"));
        }
        finite_pos("marker_size", &[self.marker_size])?;
        finite_nonneg("auto_marker_margin", &[self.auto_marker_margin])?;
        finite_nonneg("marker_clearance", &[self.marker_clearance])?;
        if !self.wheel_centres.iter().flatten().all(|v| v.is_finite()) {
            return Err(bad("wheel_centres", "must be finite"));
        }
        finite_nonneg("wheel_size", &self.wheel_size)?;
        finite_nonneg("corner_sigma", &[self.corner_sigma])?;
        if self.corner_sigma > 10.0 {
            return Err(bad("corner_sigma", "must be at most 10 px"));
        }
        finite_nonneg("marker_pose_sigma", &self.marker_pose_sigma)?;
        finite_nonneg("delay", &[self.delay])?;
        if self.delay > 0.5 {
            return Err(bad("delay", "must be at most 0.5 s"));
        }
        Ok(())
    }

    fn validate_plant(&self) -> Result<(), InvalidSetting> {
        if !self.initial_pose_error.iter().all(|x| x.is_finite()) {
            return Err(bad("initial_pose_error", "must be finite"));
        }
        finite_nonneg("lag_time_constant", &[self.lag_time_constant])?;
        if !(self.slip.is_finite() && (0.0..1.0).contains(&self.slip)) {
            return Err(bad("slip", "must lie in [0, 1)"));
        }
        finite_nonneg("velocity_noise_sigma", &self.velocity_noise_sigma)?;
        if !(self.odometry_scale_error.is_finite() && self.odometry_heading_drift.is_finite()) {
            return Err(bad(
                "odometry_scale_error",
                "odometry errors must be finite",
            ));
        }
        finite_nonneg("vibration_gain_camera", &[self.vibration_gain_camera])?;
        finite_nonneg("vibration_gain_nozzle", &[self.vibration_gain_nozzle])?;
        finite_pos("vibration_frequency_hz", &[self.vibration_frequency_hz])?;
        finite_nonneg("vibration_damping", &[self.vibration_damping])?;
        finite_nonneg(
            "vibration_accel_threshold",
            &[self.vibration_accel_threshold],
        )?;
        if self.vibration_frequency_hz * 4.0 > self.control_rate_hz {
            return Err(bad(
                "vibration_frequency_hz",
                "must be at most a quarter of control_rate_hz to integrate stably",
            ));
        }
        Ok(())
    }

    fn validate_filter(&self) -> Result<(), InvalidSetting> {
        finite_nonneg("ekf_process_sigma", &self.ekf_process_sigma)?;
        finite_nonneg("ekf_velocity_sigma", &self.ekf_velocity_sigma)?;
        finite_nonneg("ekf_scale_sigma", &[self.ekf_scale_sigma])?;
        if self.ekf_scale_sigma > 0.5 {
            return Err(bad("ekf_scale_sigma", "must be at most 0.5"));
        }
        finite_nonneg("ekf_scale_process_sigma", &[self.ekf_scale_process_sigma])?;
        if let Some(tau) = self.ekf_lag_time_constant {
            finite_nonneg("ekf_lag_time_constant", &[tau])?;
        }
        finite_nonneg("ekf_marker_sigma", &self.ekf_marker_sigma)?;
        finite_pos("ekf_corner_sigma", &[self.ekf_corner_sigma])?;
        finite_nonneg("ekf_camera_shake_gain", &[self.ekf_camera_shake_gain])?;
        finite_pos("ekf_initial_sigma", &self.ekf_initial_sigma)
    }

    fn validate_run(&self) -> Result<(), InvalidSetting> {
        if self.laps == 0 {
            return Err(bad("laps", "must be at least 1"));
        }
        finite_pos(
            "compensation_bandwidth_hz",
            &[self.compensation_bandwidth_hz],
        )?;
        if self.compensation_bandwidth_hz * 10.0 > self.control_rate_hz {
            return Err(bad(
                "compensation_bandwidth_hz",
                "must be at most a tenth of control_rate_hz to integrate stably",
            ));
        }
        finite_pos("compensation_max_rate", &[self.compensation_max_rate])?;
        finite_pos(
            "compensation_max_acceleration",
            &[self.compensation_max_acceleration],
        )?;
        finite_nonneg("compensation_max_offset", &[self.compensation_max_offset])?;
        finite_nonneg("min_segment_length", &[self.min_segment_length])?;
        finite_pos("collapse_threshold", &[self.collapse_threshold])
    }
}
