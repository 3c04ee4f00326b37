//! [`Near`]: for one body, the closed bead boxes near it, each with a lower bound on its
//! distance that stays valid while the body moves (temporal coherence per box).
//!
//! A specimen query must know every box that may be nearer than what it looks for. Walking
//! the BVH and measuring each box again at every query is most of the cost of a plan: the base
//! runs a few centimetres beside the wall for the whole print, so its query runs at most
//! samples, and its region holds every small box of a blended corner. The list here is built
//! once for a larger region and then only read: a box's bound, taken at some sample, less the
//! sum of the body's motion bounds since, is still a bound; only the boxes whose bound has
//! fallen below what must be known are measured again.
//!
//! Soundness: a closed box that is not listed had its AABB outside the body's AABB loosened by
//! `radius` when the list was built (boxes that grew or appeared since are read from the
//! specimen's log and listed if they reach the region), so it was more than `radius` from the
//! body then, and is more than `radius` less the body's motion since.

use std::collections::BinaryHeap;
use std::collections::binary_heap::PeekMut;

use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::Vector;

use super::specimen::Specimen;

/// How much further than the current query a list reaches, m: the body may move this far
/// before the list is built again.
const MARGIN: f64 = 0.1;
/// Boxes whose bound is within this of what must be known, m, are kept out of the heap: a
/// body that holds a class minimum (the wrist over the top layer, the base beside the wall)
/// has its nearest boxes due at nearly every query, and sifting them through the heap each
/// time cost more than measuring them.
const HOT_BAND: f64 = 0.02;

/// A listed box: its index and a key, a lower bound on its distance plus the body's `travel`
/// when it was taken, so that the bound now is `key − travel`, and the box's stamp when it was
/// listed. Ordered smallest key first, then by index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Entry {
    /// The key's bits as an integer ordered as `f64::total_cmp` orders the key: the heap's
    /// sifts compare two integers, and take a tenth fewer instructions than with the float
    /// compare and its tie-break.
    rank: i64,
    index: u32,
    /// How often the box had grown when it was listed: an entry from before its last growth
    /// is stale, and dropped unmeasured (the newer one stands for the box).
    stamp: u32,
}

impl Entry {
    fn new(key: f64, index: u32, stamp: u32) -> Entry {
        Entry {
            rank: flip_negative(key.to_bits() as i64),
            index,
            stamp,
        }
    }

    fn key(&self) -> f64 {
        f64::from_bits(flip_negative(self.rank) as u64)
    }
}

/// A float's bits to an integer in the float's total order, and back (it is its own
/// inverse): a negative float's magnitude bits are flipped, so that they count downwards.
fn flip_negative(bits: i64) -> i64 {
    bits ^ ((((bits >> 63) as u64) >> 1) as i64)
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        // Reversed: `BinaryHeap` is a max-heap, and the smallest bound comes first.
        (other.rank, other.index, other.stamp).cmp(&(self.rank, self.index, self.stamp))
    }
}

/// The closed boxes near one body; see the module doc.
#[derive(Clone, Debug, Default)]
pub(super) struct Near {
    /// Sum of the body's motion bounds over every interval so far, m.
    pub travel: f64,
    /// `travel` when the list was built, and its radius: `None` before the first build.
    built: Option<(f64, f64)>,
    /// The body's AABB at the build, loosened by the radius.
    region: Option<Aabb>,
    /// The listed boxes, smallest bound first, but for the hot ones. A box that grew is pushed
    /// again with no bound and a new stamp; its older entry stays until it comes up, and is
    /// then dropped unmeasured: the boxes of a curved wall's stacks grow at every run of
    /// every layer, so stale entries would otherwise fill the heap.
    entries: BinaryHeap<Entry>,
    /// Each box's stamp: how often it grew since the list was built.
    stamps: Vec<u32>,
    /// The listed boxes whose bound was last within [`HOT_BAND`] of what must be known, in
    /// no order.
    hot: Vec<Entry>,
    /// How much of the specimen's log has been read.
    log_read: usize,
}

impl Near {
    /// Makes the list valid for a query looking up to `reach` from a body whose AABB is now
    /// `aabb`: reads the boxes changed since, or builds it again when the body has moved too
    /// far for the unlisted boxes to be beyond `reach`. `gap` is a cheap lower bound on the
    /// distance to a box, for a fresh list.
    pub fn prepare(
        &mut self,
        specimen: &Specimen,
        aabb: &Aabb,
        reach: f64,
        gap: impl Fn(&Aabb) -> f64,
    ) {
        let covers = self
            .built
            .is_some_and(|(t0, r)| r - (self.travel - t0) >= reach);
        if !covers {
            let radius = reach.max(0.0) + MARGIN;
            let e = Vector::splat(radius);
            let region = Aabb::new(aabb.mins - e, aabb.maxs + e);
            let mut entries = std::mem::take(&mut self.entries).into_vec();
            entries.clear();
            self.stamps.clear();
            self.stamps.resize(specimen.box_count(), 0);
            entries.extend(specimen.closed_near(&region).map(|index| {
                Entry::new(gap(&specimen.closed(index).aabb) + self.travel, index, 0)
            }));
            self.entries = BinaryHeap::from(entries);
            self.hot.clear();
            self.built = Some((self.travel, radius));
            self.region = Some(region);
            self.log_read = specimen.log().len();
            return;
        }
        let region = self.region.expect("a built list has its region");
        for &index in &specimen.log()[self.log_read..] {
            // Its old bound is for a smaller box (or it is new): to be measured.
            if specimen.closed(index).aabb.intersects(&region) {
                let i = index as usize;
                if i >= self.stamps.len() {
                    self.stamps.resize(i + 1, 0);
                }
                self.stamps[i] += 1;
                let stamp = self.stamps[i];
                self.entries
                    .push(Entry::new(f64::NEG_INFINITY, index, stamp));
            }
        }
        self.log_read = specimen.log().len();
    }

    /// Measures again every box whose bound is below `must`: `measure(index, bound)` returns
    /// a new lower bound on the distance of box `index`, at least `bound`, and the box is
    /// listed again with it. Returns a lower bound on the distance of every box not measured,
    /// `INFINITY` when none is.
    ///
    /// A due box at the top of the heap gets its new key in place (one sift down); one still
    /// within [`HOT_BAND`] of `must` goes to the hot list instead, so no box is measured twice.
    pub fn measure_due(&mut self, must: f64, mut measure: impl FnMut(u32, f64) -> f64) -> f64 {
        let travel = self.travel;
        let mut rest = f64::INFINITY;
        let mut i = 0;
        while i < self.hot.len() {
            let e = self.hot[i];
            let bound = e.key() - travel;
            if e.stamp != self.stamps[e.index as usize] {
                self.hot.swap_remove(i);
            } else if bound < must {
                let fresh = measure(e.index, bound);
                if fresh < must + HOT_BAND {
                    self.hot[i] = Entry::new(fresh + travel, e.index, e.stamp);
                    i += 1;
                } else {
                    self.hot.swap_remove(i);
                    self.entries
                        .push(Entry::new(fresh + travel, e.index, e.stamp));
                }
            } else if bound >= must + 2.0 * HOT_BAND {
                self.hot.swap_remove(i);
                self.entries.push(e);
            } else {
                rest = rest.min(bound);
                i += 1;
            }
        }
        while let Some(mut top) = self.entries.peek_mut() {
            if top.stamp != self.stamps[top.index as usize] {
                PeekMut::pop(top);
                continue;
            }
            let bound = top.key() - travel;
            if bound >= must {
                rest = rest.min(bound);
                break;
            }
            let fresh = measure(top.index, bound);
            if fresh < must + HOT_BAND {
                let e = PeekMut::pop(top);
                self.hot.push(Entry::new(fresh + travel, e.index, e.stamp));
            } else {
                *top = Entry::new(fresh + travel, top.index, top.stamp);
            }
        }
        rest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_order_as_their_keys_do_and_keep_their_bits() {
        let keys = [
            f64::NEG_INFINITY,
            -1e300,
            -2.5,
            -f64::MIN_POSITIVE,
            -0.0,
            0.0,
            5e-324,
            0.1,
            0.1f64.next_up(),
            3.0,
            f64::INFINITY,
            f64::NAN,
        ];
        for (i, &a) in keys.iter().enumerate() {
            let ea = Entry::new(a, i as u32, 0);
            assert_eq!(ea.key().to_bits(), a.to_bits());
            for (j, &b) in keys.iter().enumerate() {
                // Reversed, as the heap wants the smallest first; the index breaks ties.
                let want = b.total_cmp(&a).then((j as u32).cmp(&(i as u32)));
                assert_eq!(ea.cmp(&Entry::new(b, j as u32, 0)), want, "{a} against {b}");
                assert_eq!(
                    Entry::new(a, 7, 0).cmp(&Entry::new(b, 7, 0)),
                    b.total_cmp(&a)
                );
            }
        }
    }
}
