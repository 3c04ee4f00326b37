//! Closed-form cases of the corridor's parts: the footprint's distance to a straight wall, the
//! reach map against the arm's own IK, a straight wall's searched path, and the stretch a
//! slot narrower than the base blocks.

use nalgebra::Point2;

use super::field::Walls;
use super::lattice::{Lattice, MIN_REACH, RowId, RowMemo};
use super::reach::{ReachMap, STEP};
use super::sides::SideMap;
use crate::kinematics::{BasePose, Joints, base_transform, nozzle_down};
use crate::pipeline::nozzle_path::blend_all;
use crate::robot::Robot;
use crate::types::Contour;
use crate::types::CorridorMethod;

fn wall(points: &[(f64, f64)], closed: bool) -> Contour {
    Contour {
        points: points.iter().map(|&(x, y)| Point2::new(x, y)).collect(),
        closed,
    }
}

#[test]
fn a_footprint_beside_a_straight_wall_is_as_far_as_its_side() {
    // A 1 × 0.8 m footprint centred at (0, -d), heading along the wall y = 0: its long side
    // is d − 0.4 from the wall; turned by 90°, its short side d − 0.5.
    let walls = Walls::new(&[wall(&[(-5.0, 0.0), (5.0, 0.0)], false)], 1.0, 0.8);
    for d in [0.55, 0.6, 0.9] {
        let along = BasePose {
            x: 0.3,
            y: -d,
            theta: 0.0,
        };
        let across = BasePose {
            theta: std::f64::consts::FRAC_PI_2,
            ..along
        };
        assert!((walls.footprint_distance(&along, 0.0, 2.0) - (d - 0.4)).abs() < 1e-12);
        assert!((walls.footprint_distance(&across, 0.0, 2.0) - (d - 0.5)).abs() < 1e-12);
        // Capped, and under the floor it answers under the floor.
        assert_eq!(walls.footprint_distance(&along, 0.0, 0.01), 0.01);
    }
    // Crossing the wall: 0 (turned across it 0.45 m away, its short side reaches 0.5 m).
    let turned = BasePose {
        x: 0.0,
        y: -0.45,
        theta: std::f64::consts::FRAC_PI_2,
    };
    assert_eq!(walls.footprint_distance(&turned, 0.0, 1.0), 0.0);
    let on = BasePose {
        x: 0.0,
        y: -0.2,
        theta: 0.3,
    };
    assert_eq!(walls.footprint_distance(&on, 0.0, 1.0), 0.0);
    // Rotated by θ, the nearest corner is at |x|·sin θ + |y|·cos θ below the centre.
    let theta: f64 = 0.4;
    let tilted = BasePose {
        x: 0.0,
        y: -1.0,
        theta,
    };
    let corner = 0.5 * theta.sin() + 0.4 * theta.cos();
    assert!((walls.footprint_distance(&tilted, 0.0, 2.0) - (1.0 - corner)).abs() < 1e-12);
}

#[test]
fn the_reach_map_never_claims_a_point_the_arm_cannot_reach() {
    let robot = Robot::builtin().unwrap();
    let (z_low, z_high) = (0.01, 0.1);
    let map = ReachMap::new(&robot, z_low, z_high);
    let base = base_transform(&BasePose::default(), robot.base.link_height);
    let margin = |q: &Joints| robot.arm.least_limit_margin(q);
    let (mut claimed, mut checked) = (0, 0);
    // Off the grid's nodes (a third of a step in), where the map takes the worst of the four
    // nodes around: wherever it says the arm keeps the lattice's least margin, the arm's own
    // IK finds the nozzle at both heights in the print class, at some rotation.
    for iy in 0..40 {
        for ix in 0..40 {
            let (u, v) = (
                -0.2 + (ix as f64 + 0.33) * 1.5 * STEP,
                -1.2 + (iy as f64 + 0.33) * 1.5 * STEP,
            );
            let r = map.at(u, v);
            if r < MIN_REACH {
                continue;
            }
            claimed += 1;
            for z in [z_low, z_high] {
                let target = base.inverse_transform_point(&nalgebra::Point3::new(u, v, z));
                let best = (0..72)
                    .filter_map(|k| {
                        let psi = k as f64 * std::f64::consts::TAU / 72.0;
                        robot
                            .arm
                            .inverse_in(&nozzle_down(&target, psi), robot.ik_class)
                    })
                    .map(|q| margin(&q))
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(
                    best > 0.0,
                    "({u:.3}, {v:.3}, {z}): map {r:.3}, IK {best:.3}"
                );
                checked += 1;
            }
        }
    }
    assert!(claimed > 100, "the map reaches only {claimed} points");
    assert_eq!(checked, 2 * claimed);
    // Far beyond the arm's reach (0.905 m from the shoulder), nothing.
    assert_eq!(map.at(2.0, 0.0), 0.0);
    assert_eq!(map.at(0.0, -1.3), 0.0);
}

fn lattice_for<'a>(robot: &Robot, walls: &'a Walls, reach: &'a ReachMap) -> Lattice<'a> {
    Lattice {
        walls,
        reach,
        need: super::need(robot),
        lead: super::lead(robot),
        pass_lead: 0.1,
        memo: None,
    }
}

#[test]
fn a_straight_wall_is_served_from_one_side_at_a_steady_offset() {
    let robot = Robot::builtin().unwrap();
    let reach = ReachMap::new(&robot, 0.01, 0.01);
    let straight = wall(&[(0.0, 0.0), (3.0, 0.0)], false);
    let walls = Walls::new(
        std::slice::from_ref(&straight),
        robot.base.length,
        robot.base.width,
    );
    let lattice = lattice_for(&robot, &walls, &reach);
    let contour = blend_all(&[straight], 0.002).swap_remove(0);
    let field = lattice.field(&contour, 0.1, &RowId::Contour((0, 0, false)));
    let chosen = field.chosen(lattice.need, 0.03).unwrap();
    for method in [CorridorMethod::Kernel, CorridorMethod::Relax] {
        let keep = lattice.need + 0.03;
        let path = lattice
            .follow(method, (&contour, &field, &chosen), 0.25, keep)
            .unwrap();
        // Along the middle of the wall (the path's ends settle over the kernels) the base
        // stands on the right (y < 0), its footprint clear of the wall by the clearance and
        // the margin, and the nozzle within the arm's reach; the offset is steady and the
        // heading within the lattice's heading range of the wall's.
        let mid: Vec<BasePose> = (0..=20)
            .map(|k| path.pose_at(0, 1.0 + 0.05 * k as f64))
            .collect();
        for p in &mid {
            assert!(p.y < 0.0, "{method:?}: {p:?}");
            assert!(
                walls.footprint_distance(p, 0.0, 1.0) >= keep - 1e-9,
                "{method:?}: {p:?}"
            );
            assert!(p.theta.abs() <= 67.5f64.to_radians() + 1e-9, "{p:?}");
        }
        let spread = mid.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max)
            - mid.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        assert!(
            spread < 0.02,
            "{method:?}: the offset wanders by {spread} m"
        );
    }
}

#[test]
fn a_slot_narrower_than_the_base_blocks_its_stretch_for_the_footprint() {
    let robot = Robot::builtin().unwrap();
    let reach = ReachMap::new(&robot, 0.01, 0.01);
    // The wall printed, y = 0 from x = 0 to 4; a second wall 0.5 m to its right from x = 1.5
    // to 2.5: the base (0.793 m wide) cannot stand between them, and beside the slot it
    // would stand over the second wall.
    let printed = wall(&[(0.0, 0.0), (4.0, 0.0)], false);
    let other = wall(&[(1.5, -0.5), (2.5, -0.5)], false);
    let walls = Walls::new(
        &[printed.clone(), other],
        robot.base.length,
        robot.base.width,
    );
    let lattice = lattice_for(&robot, &walls, &reach);
    let contour = blend_all(&[printed], 0.002).swap_remove(0);
    let field = lattice.field(&contour, 0.1, &RowId::Contour((0, 0, false)));
    let blocked = field.chosen(lattice.need, 0.0).unwrap_err();
    assert!(
        blocked.reason.starts_with("footprint"),
        "{}",
        blocked.reason
    );
    // The stretch lies over the slot (the arm's reach, under 0.9 m, lets the base stand
    // short of it only near its ends) and is more than a point long.
    assert!(blocked.s > 0.5 && blocked.until < 3.5, "{blocked:?}");
    assert!(blocked.until - blocked.s > 0.3, "{blocked:?}");
    assert!(
        blocked.s <= 1.5 + 0.9 && blocked.until >= 2.5 - 0.9,
        "{blocked:?}"
    );
}

#[test]
fn a_tight_s_is_cut_at_its_inflection_into_stretches_from_opposite_sides() {
    let robot = Robot::builtin().unwrap();
    let reach = ReachMap::new(&robot, 0.01, 0.01);
    // Two half circles of 0.4 m, over the top about (0.5, 0.5), then under about (1.3, 0.5),
    // as chords of about 6 mm: too tight for the base inside either bend. Turned half a turn
    // about (0.9, 0.5), the S is itself taken the other way, so its right side there is its
    // left side here: both sides serve a stretch symmetric about the inflection, and the cut
    // is its middle.
    let pi = std::f64::consts::PI;
    let arc = |c: f64, a0: f64, a1: f64| {
        (0..200).map(move |k| {
            let t = a0 + (a1 - a0) * k as f64 / 200.0;
            (c + 0.4 * t.cos(), 0.5 + 0.4 * t.sin())
        })
    };
    let mut points: Vec<(f64, f64)> = arc(0.5, pi, 0.0).chain(arc(1.3, pi, 2.0 * pi)).collect();
    points.push((1.7, 0.5));
    let s = wall(&points, false);
    let walls = Walls::new(
        std::slice::from_ref(&s),
        robot.base.length,
        robot.base.width,
    );
    let lattice = lattice_for(&robot, &walls, &reach);
    let contour = blend_all(&[s], 0.002).swap_remove(0);
    let len = contour.length();
    // One side alone does not serve it.
    let field = lattice.field(&contour, 0.0, &RowId::Contour((0, 0, false)));
    assert!(field.chosen(lattice.need, 0.0).is_err());
    let map = SideMap::new(&lattice, &contour, 0.0, (0, 0, false));
    let pieces = map
        .pieces(len, lattice.pass_lead, (lattice.need, lattice.need))
        .unwrap();
    assert_eq!(pieces.len(), 2, "{pieces:?}");
    let (a, b) = (pieces[0], pieces[1]);
    assert!(a.0 == 0.0 && a.1 == b.0 && b.1 == len, "{pieces:?}");
    assert!((a.1 - 0.5 * len).abs() < 0.03, "cut at {} of {len}", a.1);
    assert!((contour.at(a.1).0 - Point2::new(0.9, 0.5)).norm() < 0.03);
    // The first bend (clockwise as drawn) from its outside: the wall's left; the second
    // from its right.
    assert!(a.2 && !b.2, "{pieces:?}");
}

/// A station's states are a function of its index alone: a lattice over longer or shorter
/// leads, built from the rows another lead left in the memo, is the one built afresh, to the
/// bit, on a whole wall and on a stretch of it cut at its inflection (whose stations past
/// the cut run on along the wall).
#[test]
fn a_lattice_over_other_leads_from_the_memo_is_the_one_built_afresh() {
    let robot = Robot::builtin().unwrap();
    let reach = ReachMap::new(&robot, 0.01, 0.01);
    let s = wall(
        &crate::s_wall(120)
            .iter()
            .map(|p| (p.x, p.y))
            .collect::<Vec<_>>(),
        false,
    );
    let walls = Walls::new(
        std::slice::from_ref(&s),
        robot.base.length,
        robot.base.width,
    );
    let memo = RowMemo::default();
    let at = |pass_lead: f64, kept: bool| Lattice {
        pass_lead,
        memo: kept.then_some(&memo),
        ..lattice_for(&robot, &walls, &reach)
    };
    let whole = blend_all(&[s], 0.002).swap_remove(0);
    let half = whole.stretch(0.0, 0.5 * whole.length(), false);
    assert_eq!(half.cut_ends(), (false, true));
    let ids = [
        RowId::Contour((0, 0, false)),
        RowId::Stretch((0, 0, false), 0, half.length().to_bits(), false),
    ];
    for (contour, id) in [&whole, &half].into_iter().zip(&ids) {
        let grid = super::lattice::Grid::WIDE;
        // Filled at one lead, then asked for a longer one (kept rows extended), a shorter
        // one and one between (both within those kept, so no row is computed again).
        at(0.1, true).field_on(contour, 0.1, grid, id);
        let mut longest = None;
        for pass_lead in [0.35, 0.02, 0.2] {
            let kept = at(pass_lead, true).field_on(contour, 0.1, grid, id);
            let fresh =
                at(pass_lead, false).field_on(contour, 0.1, grid, &RowId::Contour((0, 0, false)));
            assert_eq!(
                (kept.s0, kept.ds, kept.st.len()),
                (fresh.s0, fresh.ds, fresh.st.len())
            );
            for k in 0..fresh.st.len() {
                for q in 0..grid.states() {
                    let (a, b) = (kept.state(k, q), fresh.state(k, q));
                    assert!(a.0.to_bits() == b.0.to_bits() && a.1.to_bits() == b.1.to_bits());
                }
            }
            match &longest {
                None => longest = Some(kept),
                Some(l) => assert!(kept.shares_rows(l), "rows computed again"),
            }
        }
    }
}
