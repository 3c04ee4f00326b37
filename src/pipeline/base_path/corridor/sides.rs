//! Sides of one wall: where neither side of an open wall can host the base all along (an S
//! whose bends are too tight for the base on their inner sides), the wall is cut into
//! stretches printed from alternate sides, the base driving round the wall's end between them
//! ([`super::travel`]).
//!
//! **The side map.** At each station of the wall, whether the lattice admits a base pose on
//! its right (the wall as drawn) and on its left (the wall taken the other way), with the
//! wider shifts of a stretch's lattice. A cut goes in the middle of the run of stations where
//! both sides admit one, just before the side in use stops serving: the fewest stretches, and
//! each cut as far as the lattice allows from where either side stops, which leaves the most
//! room for the leads at the cut (they follow the wall with the flow off, onto the stretch
//! beyond). Each stretch then gets its own lattice path; a cut the map allows but a stretch's
//! path cannot pass is refused there, with its reason.

use super::lattice::{Blocked, Field, Grid, Lattice, RowId, STATION};
use crate::pipeline::nozzle_path::BlendedContour;

/// An open wall's lattices on both of its sides, with the wider shifts.
pub(super) struct SideMap {
    right: Field,
    left: Field,
}

/// A stretch of a wall: from, to (arc lengths along it, m) and whether it is printed from the
/// wall's left (taken the other way round).
pub(super) type Piece = (f64, f64, bool);

impl SideMap {
    pub(super) fn new(
        lattice: &Lattice,
        wall: &BlendedContour,
        max_margin: f64,
        key: super::Key,
    ) -> SideMap {
        let len = wall.length();
        let side = |left| RowId::Side(key, left);
        let left = wall.stretch(0.0, len, true);
        SideMap {
            right: lattice.field_on(wall, max_margin, Grid::WIDE, &side(false)),
            left: lattice.field_on(&left, max_margin, Grid::WIDE, &side(true)),
        }
    }

    /// The stretches of `wall` (of length `len`), each printed from one side, that keep the
    /// footprint `keep` (`need` and the candidate's margin) from every wall, with `pass_lead`
    /// of lead at each end; `Ok` with one stretch only if one side admits a pose all along.
    pub(super) fn pieces(
        &self,
        len: f64,
        pass_lead: f64,
        (need, keep): (f64, f64),
    ) -> Result<Vec<Piece>, Blocked> {
        let (f, n) = (&self.right, self.right.st.len());
        let keep = keep as f32;
        let s_of = |k: usize| f.s0 + k as f64 * f.ds;
        let used = -pass_lead - STATION..=len + pass_lead + STATION;
        // The left field's stations are the right's, taken from the other end.
        let admits = |k: usize| (f.admits(k, keep).1, self.left.admits(n - 1 - k, keep).1);
        let mut side: Option<bool> = None;
        let mut both_from: Option<usize> = None;
        let mut cuts: Vec<(f64, bool)> = Vec::new();
        for k in (0..n).filter(|&k| used.contains(&s_of(k))) {
            let here = match admits(k) {
                (false, false) => return Err(self.neither(k, keep, need as f32)),
                (true, true) => {
                    both_from.get_or_insert(k);
                    continue;
                }
                (right, _) => !right,
            };
            match side {
                Some(cur) if cur != here => {
                    let Some(a) = both_from else {
                        return Err(Blocked {
                            s: s_of(k - 1),
                            until: s_of(k),
                            at: f.st[k].0,
                            reason: format!(
                                "footprint: the wall's {} side stops serving here and its {} \
                                 side starts, with no station between where both do (no place \
                                 for a cut)",
                                name(cur),
                                name(here)
                            ),
                            empty: false,
                        });
                    };
                    let cut = (0.5 * (s_of(a) + s_of(k - 1))).clamp(0.0, len);
                    cuts.push((cut, cur));
                }
                _ => {}
            }
            side = Some(here);
            both_from = None;
        }
        let mut pieces = Vec::with_capacity(cuts.len() + 1);
        let mut from = 0.0;
        for &(cut, left) in &cuts {
            pieces.push((from, cut, left));
            from = cut;
        }
        pieces.push((from, len, side.unwrap_or(false)));
        Ok(pieces)
    }

    /// Why no side serves station `k`: the run of stations around it where neither does
    /// (`empty` where at one of them neither does even at `need`).
    fn neither(&self, k: usize, keep: f32, need: f32) -> Blocked {
        let (f, n) = (&self.right, self.right.st.len());
        let none_at =
            |i: usize, keep: f32| !f.admits(i, keep).1 && !self.left.admits(n - 1 - i, keep).1;
        let none = |i: usize| none_at(i, keep);
        let (mut a, mut b) = (k, k);
        while a > 0 && none(a - 1) {
            a -= 1;
        }
        while b + 1 < n && none(b + 1) {
            b += 1;
        }
        let reached = (a..=b).any(|i| f.admits(i, keep).0 || self.left.admits(n - 1 - i, keep).0);
        Blocked {
            s: f.s0 + a as f64 * f.ds,
            until: f.s0 + b as f64 * f.ds,
            at: f.st[a].0,
            reason: if reached {
                format!(
                    "footprint: on either side of the wall, every base pose from which the arm \
                     reaches the nozzle comes within {keep:.3} m of a wall"
                )
            } else {
                "reach: the arm reaches the nozzle from no base pose on either side of the wall"
                    .into()
            },
            empty: (a..=b).any(|i| none_at(i, need)),
        }
    }
}

fn name(left: bool) -> &'static str {
    if left { "left" } else { "right" }
}
