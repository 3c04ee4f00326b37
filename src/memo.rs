//! A small per-thread memo for pure, costly functions of their arguments.
//!
//! The speed search and the hints re-plan one print many times at other speeds, and each plan
//! rebuilds what does not depend on the speed (the base ring's polygon takes seconds on an open
//! S wall). A memo keyed by the exact bits of the arguments gives each rebuild the value first
//! computed, so outputs stay byte-identical. It is per thread, so parallel batches share
//! nothing; it holds the values of one group of arguments (one print's walls) and forgets them
//! when another comes (a value computed while another group came and went, as when a rayon
//! worker waiting inside one plan runs another's, is not kept); and it keeps values up to a
//! total weight, then stops admitting (the
//! searches ask for the same values in the same order on every plan, so keeping the first ones
//! serves them where evicting the oldest would miss every time).

use std::cell::RefCell;

/// Values of one group, by key, up to a total weight.
#[derive(Debug)]
pub struct Memo<G, K, V> {
    kept: RefCell<Kept<G, K, V>>,
    capacity: usize,
}

#[derive(Debug)]
struct Kept<G, K, V> {
    group: Option<G>,
    entries: Vec<(K, V)>,
    weight: usize,
    /// Counts the groups taken in turn: a value computed while another group came and went
    /// (a `compute` that used the memo for another print, or a task a waiting rayon worker
    /// ran meanwhile) is not kept under the group now there.
    turn: u64,
}

impl<G: PartialEq, K: PartialEq, V: Clone> Memo<G, K, V> {
    /// An empty memo of at most `capacity` total weight.
    pub const fn new(capacity: usize) -> Memo<G, K, V> {
        Memo {
            kept: RefCell::new(Kept {
                group: None,
                entries: Vec::new(),
                weight: 0,
                turn: 0,
            }),
            capacity,
        }
    }

    /// The value kept for `key` in `group`, or `compute()`'s (kept if its `weight` fits).
    pub fn get_or(
        &self,
        group: G,
        key: K,
        weight: impl FnOnce(&V) -> usize,
        compute: impl FnOnce() -> V,
    ) -> V {
        let turn = {
            let mut kept = self.kept.borrow_mut();
            if kept.group.as_ref() != Some(&group) {
                *kept = Kept {
                    group: Some(group),
                    entries: Vec::new(),
                    weight: 0,
                    turn: kept.turn + 1,
                };
            } else if let Some((_, v)) = kept.entries.iter().find(|(k, _)| *k == key) {
                return v.clone();
            }
            kept.turn
        };
        // Computed with no borrow held: `compute` may use the memo.
        let v = compute();
        let w = weight(&v);
        let mut kept = self.kept.borrow_mut();
        if kept.turn == turn && kept.weight + w <= self.capacity {
            kept.weight += w;
            kept.entries.push((key, v.clone()));
        }
        v
    }
}

/// The exact bits of points, for a key: equal keys, equal inputs (−0 and 0 differ, which only
/// costs a recomputation).
pub fn point_bits<'a>(points: impl IntoIterator<Item = &'a nalgebra::Point2<f64>>) -> Vec<u64> {
    points
        .into_iter()
        .flat_map(|p| [p.x.to_bits(), p.y.to_bits()])
        .collect()
}

/// The exact bits of contours (closed or not, length, points), for a group key: the walls
/// of one print.
pub fn contour_bits(contours: &[crate::types::Contour]) -> Vec<u64> {
    let mut bits = Vec::new();
    for c in contours {
        bits.extend([u64::from(c.closed), c.points.len() as u64]);
        bits.extend(point_bits(&c.points));
    }
    bits
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    #[test]
    fn values_are_kept_by_group_and_key_up_to_the_weight() {
        let memo: Memo<u8, u32, u32> = Memo::new(2);
        let calls = Cell::new(0);
        let get = |g: u8, x: u32| {
            memo.get_or(
                g,
                x,
                |_| 1,
                || {
                    calls.set(calls.get() + 1);
                    x * x + u32::from(g)
                },
            )
        };
        assert_eq!(get(0, 3), 9);
        assert_eq!(get(0, 3), 9);
        assert_eq!(calls.get(), 1);
        get(0, 4);
        // Full: 5 is computed every time, 3 and 4 stay kept.
        get(0, 5);
        get(0, 5);
        assert_eq!(calls.get(), 4);
        get(0, 4);
        get(0, 3);
        assert_eq!(calls.get(), 4);
        // Another group forgets the first.
        assert_eq!(get(1, 3), 10);
        assert_eq!(get(0, 3), 9);
        assert_eq!(calls.get(), 6);
    }

    /// A value computed while the memo served another group is not kept under that group.
    #[test]
    fn a_value_computed_across_another_group_is_not_kept_under_it() {
        let memo: Memo<u8, u32, u32> = Memo::new(10);
        // Group 0's key 7 is computed while group 1's key 1 is asked for (and kept).
        let outer = memo.get_or(0, 7, |_| 1, || memo.get_or(1, 1, |_| 1, || 11) + 70);
        assert_eq!(outer, 81);
        // Group 1 asked for key 7 computes its own value, not group 0's.
        assert_eq!(memo.get_or(1, 7, |_| 1, || 17), 17);
        assert_eq!(memo.get_or(1, 1, |_| 1, || 0), 11);
    }
}
