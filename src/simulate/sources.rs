//! The error sources of the simulated world, each one switchable, for the error budget: the
//! deposition error with one source alone, and with all but one (`docs/simulator.md`).
//!
//! Only the world changes: the filter, the controller and the compensation keep their
//! settings (the noise the filter assumes, its survey prior), as a robot configured once
//! would, so a row says what that source costs the system as designed. The one model the
//! filter takes from the world, the base's lag (`ekf_lag_time_constant` unset), follows it.

use super::SimConfig;

/// One source of error in the simulated world.
#[derive(Debug, Clone, Copy)]
pub struct Source {
    /// Short name, as in the table.
    pub name: &'static str,
    /// The settings it is made of.
    pub settings: &'static str,
    off: fn(&mut SimConfig),
}

impl Source {
    /// Switches this source off in `cfg`.
    pub fn switch_off(&self, cfg: &mut SimConfig) {
        (self.off)(cfg);
    }
}

/// Every source, in the table's order.
pub const SOURCES: [Source; 7] = [
    Source {
        name: "marker survey",
        settings: "marker_pose_sigma",
        off: |c| c.marker_pose_sigma = [0.0; 3],
    },
    Source {
        name: "detection noise",
        settings: "corner_sigma",
        off: |c| c.corner_sigma = 0.0,
    },
    Source {
        name: "delay",
        settings: "delay",
        off: |c| c.delay = 0.0,
    },
    Source {
        name: "odometry drift",
        settings: "odometry_scale_error, odometry_heading_drift",
        off: |c| {
            c.odometry_scale_error = 0.0;
            c.odometry_heading_drift = 0.0;
        },
    },
    Source {
        name: "slip",
        settings: "slip",
        off: |c| c.slip = 0.0,
    },
    Source {
        name: "vibration",
        settings: "vibration_gain_camera, vibration_gain_nozzle",
        off: |c| {
            c.vibration_gain_camera = 0.0;
            c.vibration_gain_nozzle = 0.0;
        },
    },
    Source {
        name: "MPC tracking (base lag, velocity noise)",
        settings: "lag_time_constant, velocity_noise_sigma",
        // A filter left to follow the plant's lag (the default) is identified on a base without
        // one; noise settings stay as the filter assumes them.
        off: |c| {
            c.lag_time_constant = 0.0;
            c.velocity_noise_sigma = [0.0; 3];
        },
    },
];

/// `cfg` with every source off.
pub fn all_off(cfg: &SimConfig) -> SimConfig {
    let mut c = cfg.clone();
    for s in &SOURCES {
        s.switch_off(&mut c);
    }
    c
}

/// `cfg` with only source `i` on.
pub fn only(cfg: &SimConfig, i: usize) -> SimConfig {
    let mut c = cfg.clone();
    for (k, s) in SOURCES.iter().enumerate() {
        if k != i {
            s.switch_off(&mut c);
        }
    }
    c
}

/// `cfg` with source `i` off.
pub fn without(cfg: &SimConfig, i: usize) -> SimConfig {
    let mut c = cfg.clone();
    SOURCES[i].switch_off(&mut c);
    c
}
