//! Output files: the per-step CSV and the JSON metrics. Fixed formatting, fixed column order,
//! so the same run gives byte-identical files.

use std::io::{BufWriter, Write};

use super::{Metrics, SimError, SimOutcome};

/// CSV header, one column per `SimSample` value.
const HEADER: &str = "t,layer,lap,extruding,visible,\
plan_x,plan_y,plan_theta,true_x,true_y,true_theta,est_x,est_y,est_theta,\
odom_x,odom_y,odom_theta,cmd_vx,cmd_vy,cmd_omega,\
nozzle_plan_x,nozzle_plan_y,nozzle_plan_z,nozzle_x,nozzle_y,nozzle_z,\
nozzle_alt_x,nozzle_alt_y,nozzle_alt_z,correction_x,correction_y";

/// Writes one row per control step: planned, true, estimated and odometry base poses, the
/// command, the planned, deposited and alternative-policy nozzle positions, and the
/// compensating arm's correction (base frame). Values are in SI units with 6 decimals (µm,
/// µrad).
pub fn write_csv(out: &SimOutcome, w: impl Write) -> Result<(), SimError> {
    let mut w = BufWriter::new(w);
    writeln!(w, "{HEADER}")?;
    for s in &out.samples {
        write!(
            w,
            "{:.6},{},{},{},{}",
            s.t,
            s.layer,
            s.lap,
            u8::from(s.extruding),
            s.visible
        )?;
        for v in [
            &s.planned,
            &s.truth,
            &s.estimate,
            &s.odometry,
            &s.command,
            &s.nozzle_planned,
            &s.nozzle_deposited,
            &s.nozzle_alternative,
        ] {
            write!(w, ",{:.6},{:.6},{:.6}", v[0], v[1], v[2])?;
        }
        writeln!(w, ",{:.6},{:.6}", s.correction[0], s.correction[1])?;
    }
    w.flush()?;
    Ok(())
}

/// Writes the metrics as pretty-printed JSON (struct field order, no maps).
pub fn write_metrics_json(metrics: &Metrics, w: impl Write) -> Result<(), SimError> {
    let mut w = BufWriter::new(w);
    serde_json::to_writer_pretty(&mut w, metrics).map_err(std::io::Error::from)?;
    writeln!(w)?;
    w.flush()?;
    Ok(())
}
