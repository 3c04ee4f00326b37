//! What the commands print on success: the plan's summary, the check's, the speed search.

use std::fmt::Write as _;
use std::path::Path;

use crate::pipeline::base_path::OffsetSource;
use crate::plan::PlanSummary;
use crate::robot::{ClearanceClass, Robot};
use crate::types::{Extreme, Margins};

/// A specimen's bounding box, world metres (`min`, `max`).
pub type Extent = Option<(nalgebra::Point2<f64>, nalgebra::Point2<f64>)>;

/// The summary line on the specimen's extent (empty without one): a drawing read in the wrong
/// units shows at a glance.
fn extent_text(extent: Extent) -> String {
    match extent {
        Some((lo, hi)) => format!(
            "  extent {:.3} m × {:.3} m (x {:.3} to {:.3} m, y {:.3} to {:.3} m)\n",
            hi.x - lo.x,
            hi.y - lo.y,
            lo.x,
            hi.x,
            lo.y,
            hi.y
        ),
        None => String::new(),
    }
}

/// One line on the speed search.
pub fn headroom_text(h: &crate::diagnose::SpeedHeadroom) -> String {
    if h.budget_ran_out {
        return format!(
            "  nozzle speed {:.4} m/s plans; the speed search stopped there at its budget \
             ({:.0e} samples of dry runs), so a higher one may plan too\n",
            h.speed,
            crate::diagnose::BUDGET_SAMPLES
        );
    }
    match (&h.binding, &h.at) {
        (Some(b), Some(at)) => format!(
            "  highest feasible nozzle speed {:.4} m/s; above it the {b} binds ({at})\n",
            h.speed
        ),
        (Some(b), None) => format!(
            "  highest feasible nozzle speed {:.4} m/s; above it: {b}\n",
            h.speed
        ),
        (None, _) => format!(
            "  every limit holds up to {:.1} m/s, the fastest speed searched\n",
            h.speed
        ),
    }
}

/// "SPECIMEN on ROBOT: N layers, T s, S samples at R Hz, nozzle V m/s": how a summary starts.
fn headline(specimen: &Path, robot: &Robot, s: &PlanSummary) -> String {
    format!(
        "{} on {}: {} layers, {:.1} s, {} samples at {} Hz, nozzle {:.4} m/s",
        specimen.display(),
        robot.name,
        s.layers.len(),
        s.duration,
        s.samples,
        s.rate,
        s.speed
    )
}

/// The human summary printed after a successful plan that wrote `files` (trajectory,
/// report); `extent` is the specimen's.
pub fn plan_summary(
    specimen: &Path,
    robot: &Robot,
    s: &PlanSummary,
    extent: Extent,
    files: (&Path, &Path),
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "planned {}", headline(specimen, robot, s));
    out.push_str(&extent_text(extent));
    let contours = match (s.contours, s.contour_closed) {
        (1, true) => format!("contour {:.3} m (closed)", s.contour_length),
        (1, false) => format!("contour {:.3} m (open)", s.contour_length),
        (n, _) => format!("{n} contours {:.3} m", s.contour_length),
    };
    let _ = writeln!(
        out,
        "  base offset {:.3} m ({}), base path {:.3} m, {contours}, class {}, corner deviation \
         {:.2} mm",
        s.base.offset,
        match s.base.offset_source {
            OffsetSource::Reach => "from the arm's reach",
            OffsetSource::Given => "given",
        },
        s.base.path_length,
        s.ik_class,
        s.corner_deviation * 1e3
    );
    base_path_line(&mut out, s);
    if let Some(c) = s.conditioning.describe() {
        let _ = writeln!(out, "  conditioning: {c}");
    }
    if s.travel.moves > 0 {
        let _ = writeln!(
            out,
            "  {} travel moves, {:.3} m in {:.1} s; flow off for {:.1} s between the first and \
             last bead",
            s.travel.moves, s.travel.distance, s.travel.time, s.extrusion_off_time
        );
    }
    material_line(&mut out, s);
    hose_line(&mut out, s);
    floor_line(&mut out, s);
    margins_table(&mut out, &s.margins);
    clearances_table(&mut out, s);
    let _ = writeln!(
        out,
        "  wrote {} and {}",
        files.0.display(),
        files.1.display()
    );
    out
}

/// Which strategy found the base path, and why; the cuts and the back-off before parking.
fn base_path_line(out: &mut String, s: &PlanSummary) {
    let _ = match (s.base_path, &s.base_path_fallback) {
        ("ring", _) => writeln!(out, "  base path: the offset ring"),
        ("stand", Some(why)) => writeln!(
            out,
            "  base path: the base standing still, as neither the offset ring nor the searched \
             path found a plan (the ring: {why})"
        ),
        (name, Some(why)) => writeln!(
            out,
            "  base path: {name}, as the offset ring found no plan: {why}"
        ),
        (name, None) => writeln!(out, "  base path: {name} (the only strategy allowed)"),
    };
    for c in &s.base.cuts {
        let _ = writeln!(
            out,
            "  cut for its sides: {} at {:.3} m along it (nozzle at ({:.3}, {:.3}) m), the \
             stretches on either side printed from opposite sides of the wall",
            c.contour, c.s, c.x, c.y
        );
    }
    if s.park_back_off > 0.0 {
        let _ = writeln!(
            out,
            "  before the move to park, which would come down on the print, the base backs \
             {:.3} m straight off it",
            s.park_back_off
        );
    }
}

/// The human summary of a successful check; `extent` is the specimen's.
pub fn check_summary(specimen: &Path, robot: &Robot, s: &PlanSummary, extent: Extent) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "ok {}, base offset {:.3} m",
        headline(specimen, robot, s),
        s.base.offset
    );
    out.push_str(&extent_text(extent));
    base_path_line(&mut out, s);
    material_line(&mut out, s);
    hose_line(&mut out, s);
    floor_line(&mut out, s);
    if let Some(c) = s.conditioning.describe() {
        let _ = writeln!(out, "  conditioning: {c}");
    }
    if let Some(w) = crate::cli::batch::worst_margin(s, robot) {
        let _ = writeln!(out, "  worst margin: {w}");
    }
    out
}

/// What the print takes: bead, volume, mass, pump rate and time.
fn material_line(out: &mut String, s: &PlanSummary) {
    let m = &s.material;
    let _ = writeln!(
        out,
        "  material: {:.3} m of {:.0} × {:.0} mm bead, {:.4} m³ ({:.1} kg at {:.0} kg/m³), pump \
         {:.2} L/min; flow on {:.1} s of the {:.1} s from first to last bead",
        m.extruded_length_m,
        m.bead_width_m * 1e3,
        m.layer_height_m * 1e3,
        m.volume_m3,
        m.mass_kg,
        m.density_kg_m3,
        m.pump_rate_l_per_min,
        m.flow_time_s,
        m.print_time_s
    );
}

/// The hose, when its pump is placed or its winding limited: the winding, the reach and
/// how many layers were printed the other way round.
fn hose_line(out: &mut String, s: &PlanSummary) {
    let h = &s.hose;
    if h.anchor.is_none() && h.max_turns.is_none() {
        return;
    }
    let cw = h
        .layer_directions
        .iter()
        .filter(|d| **d == crate::pipeline::hose::Direction::Cw)
        .count();
    let limit = h
        .max_turns
        .map_or(String::new(), |n| format!(" (limit {n})"));
    let reach = h
        .max_distance_m
        .zip(h.length_m)
        .map_or(String::new(), |(d, l)| {
            format!(", at most {d:.2} m from the pump, about {l:.1} m of hose")
        });
    let _ = writeln!(
        out,
        "  hose: winds at most {:.3} turns around the specimen{limit}{reach}; {cw} of {} layers \
         printed clockwise",
        h.max_winding_turns,
        h.layer_directions.len()
    );
}

/// The uneven floor, when one is given: how the layers level out and how the base stands.
fn floor_line(out: &mut String, s: &PlanSummary) {
    let Some(f) = &s.floor else { return };
    let _ = writeln!(
        out,
        "  floor: {:.1} mm of relief under the first layer, flat after {} layers (the floor's \
         influence down {:.3} a layer, beads at most {:.1} mm); the base tilts at most {:.2}° \
         (limit {}°)",
        f.relief_m * 1e3,
        f.layers_to_flat,
        f.influence_step,
        f.max_bead_height_m * 1e3,
        f.max_base_tilt_deg,
        f.base_tilt_limit_deg
    );
}

/// The worst margin of every check, with where it occurred.
fn margins_table(out: &mut String, m: &Margins) {
    let _ = writeln!(
        out,
        "  {:<24} {:>10} {:<11} where (nozzle position)",
        "worst margins", "value", "unit"
    );
    let rows: [(&str, &Option<Extreme>, f64, &str); 15] = [
        (
            "joint position margin",
            &m.joint_position_margin,
            1.0,
            "rad",
        ),
        (
            "joint velocity",
            &m.joint_velocity_fraction,
            100.0,
            "% of limit",
        ),
        (
            "joint acceleration",
            &m.joint_acceleration_fraction,
            100.0,
            "% of limit",
        ),
        ("joint jerk (peak)", &m.peak_joint_jerk, 1.0, "rad/s³"),
        (
            "base velocity",
            &m.base_velocity_fraction,
            100.0,
            "% of limit",
        ),
        (
            "base acceleration",
            &m.base_acceleration_fraction,
            100.0,
            "% of limit",
        ),
        ("base accel. (peak)", &m.peak_base_acceleration, 1.0, "m/s²"),
        (
            "base ang. accel.",
            &m.peak_base_angular_acceleration,
            1.0,
            "rad/s²",
        ),
        ("base clearance", &m.base_clearance, 1e3, "mm"),
        ("tracking error", &m.tracking_position_error, 1e3, "mm"),
        ("nozzle tilt", &m.tracking_axis_error, 1.0, "rad"),
        ("manipulability", &m.manipulability, 1.0, ""),
        ("wrist |q5| margin", &m.wrist_singularity, 1.0, "rad"),
        ("elbow margin", &m.elbow_singularity, 1.0, "rad"),
        ("shoulder margin", &m.shoulder_singularity, 1.0, "m"),
    ];
    for (name, e, scale, unit) in rows {
        if let Some(e) = e {
            let at = &e.at;
            let joint = at
                .joint
                .as_ref()
                .map(|j| format!("{j}, "))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "    {name:<22} {:>10.4} {unit:<11} {joint}layer {}, t = {:.2} s, ({:.3}, {:.3}) m",
                e.value * scale,
                at.layer,
                at.t,
                at.x,
                at.y
            );
        }
    }
}

/// The minimum clearance of every collision pair class, with its threshold and bodies.
fn clearances_table(out: &mut String, s: &PlanSummary) {
    let _ = writeln!(out, "  minimum clearances (threshold):");
    for class in ClearanceClass::ALL {
        if let Some(c) = s.clearances.get(class) {
            let _ = writeln!(
                out,
                "    {:<22} {:>10.1} mm ({:>4.1})  {} – {}, layer {}, t = {:.3} s, at ({:.3}, {:.3}, {:.3}) m",
                class.to_string(),
                c.value * 1e3,
                c.threshold * 1e3,
                c.bodies[0],
                c.bodies[1],
                c.layer,
                c.t,
                c.point[0],
                c.point[1],
                c.point[2]
            );
        }
    }
}
