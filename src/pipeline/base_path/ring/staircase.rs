//! The synchronisation map's arithmetic: a monotone staircase `F(s)` and its average under a
//! triangular kernel, tabulated as a piecewise cubic.

use crate::geometry::polyline::Cursor;

/// A monotone staircase `F(s)` given by knots in ascending `s`: linear between them, with a
/// jump where two share an `s`. Beyond the knots `F` continues with slope `end_slope`.
#[derive(Clone, Debug)]
pub(super) struct Staircase {
    s: Vec<f64>,
    value: Vec<f64>,
    /// A = ∫ F from the first knot to each knot.
    area: Vec<f64>,
    /// B = ∫ A from the first knot to each knot.
    area2: Vec<f64>,
    end_slope: f64,
}

/// The cubic that `B = ∫∫F` is on one stretch: `B(origin + d) = b + d·(a + d·(f/2 + d·m/6))`.
pub(super) struct Local {
    origin: f64,
    b: f64,
    a: f64,
    f: f64,
    m: f64,
}

impl Local {
    /// The same cubic about `x`: `[B, B′, B″/2, B‴/6]` there.
    fn taylor(&self, x: f64) -> [f64; 4] {
        let (d, m) = (x - self.origin, self.m);
        [
            self.b + d * (self.a + d * (0.5 * self.f + d * m / 6.0)),
            self.a + d * (self.f + 0.5 * d * m),
            0.5 * (self.f + d * m),
            m / 6.0,
        ]
    }
}

impl Staircase {
    pub(super) fn new(knots: &[(f64, f64)], end_slope: f64) -> Staircase {
        // Where laps meet, rounding can put a knot a few ulps before the one ahead of it.
        let s: Vec<f64> = knots
            .iter()
            .scan(f64::NEG_INFINITY, |last, k| {
                *last = k.0.max(*last);
                Some(*last)
            })
            .collect();
        let value: Vec<f64> = knots.iter().map(|k| k.1).collect();
        let mut area = Vec::with_capacity(knots.len());
        let mut area2 = Vec::with_capacity(knots.len());
        let (mut a, mut b) = (0.0, 0.0);
        area.push(a);
        area2.push(b);
        for i in 1..s.len() {
            let (dx, f0, f1) = (s[i] - s[i - 1], value[i - 1], value[i]);
            let slope = if dx > 0.0 { (f1 - f0) / dx } else { 0.0 };
            b += dx * (a + dx * (0.5 * f0 + dx * slope / 6.0));
            a += 0.5 * dx * (f0 + f1);
            area.push(a);
            area2.push(b);
        }
        Staircase {
            s,
            value,
            area,
            area2,
            end_slope,
        }
    }

    /// The cubic of `B` on the stretch that holds `x`, continued beyond the knots; `cursor`
    /// for the search.
    fn local(&self, x: f64, cursor: &Cursor) -> Local {
        let n = self.s.len();
        // Beyond an end F continues from the end knot's value, past any jump there.
        let end = |k: usize| Local {
            origin: self.s[k],
            b: self.area2[k],
            a: self.area[k],
            f: self.value[k],
            m: self.end_slope,
        };
        if x < self.s[0] {
            return end(0);
        }
        if x > self.s[n - 1] {
            return end(n - 1);
        }
        let i = cursor.upper(&self.s, x).clamp(1, n - 1) - 1;
        let ds = self.s[i + 1] - self.s[i];
        let f0 = self.value[i];
        Local {
            origin: self.s[i],
            b: self.area2[i],
            a: self.area[i],
            f: f0,
            m: if ds > 0.0 {
                (self.value[i + 1] - f0) / ds
            } else {
                0.0
            },
        }
    }

    /// The average of F under a triangular kernel of half-width `w`.
    ///
    /// The triangle is the box filter applied twice, so the average is C¹ even where `F`
    /// jumps: `avg(s) = (B(s+w) − 2B(s) + B(s−w)) / w²`. That is one cubic between
    /// consecutive knots shifted by −w, 0 and +w, tabulated here once: a sample then costs a
    /// search and a cubic, not three second integrals.
    pub(super) fn averaged(&self, w: f64) -> Averaged {
        // Three ascending runs, which the sort merges.
        let mut breaks: Vec<f64> = [-w, 0.0, w]
            .iter()
            .flat_map(|d| self.s.iter().map(move |s| s + d))
            .collect();
        breaks.sort_by(f64::total_cmp);
        breaks.dedup();
        // The three points each piece reads move forward together: a cursor each.
        let cursors: [Cursor; 3] = Default::default();
        let n = breaks.len();
        // Piece k holds [breaks[k − 1], breaks[k]); piece 0 all before the first break and
        // piece n all from the last. Each is taken about its start, from a point inside it.
        let pieces = (0..=n)
            .map(|k| {
                let origin = breaks[k.saturating_sub(1)];
                let inside = match k {
                    0 => origin - 1.0,
                    k if k == n => origin + 1.0,
                    _ => 0.5 * (origin + breaks[k]),
                };
                let term = |d: f64, c: &Cursor| self.local(inside + d, c).taylor(origin + d);
                let (ahead, here, behind) = (
                    term(w, &cursors[0]),
                    term(0.0, &cursors[1]),
                    term(-w, &cursors[2]),
                );
                Piece {
                    origin,
                    cubic: std::array::from_fn(|j| {
                        (ahead[j] - 2.0 * here[j] + behind[j]) / (w * w)
                    }),
                }
            })
            .collect();
        Averaged {
            breaks,
            pieces,
            cursor: Cursor::default(),
        }
    }

    /// The largest rise of F over any stretch of `span` or less: the size of its jumps.
    pub(super) fn largest_jump(&self, span: f64) -> f64 {
        let mut best = 0.0f64;
        let mut j = 0;
        for i in 0..self.s.len() {
            while self.s[i] - self.s[j] > span {
                j += 1;
            }
            best = best.max((self.value[i] - self.value[j]).abs());
        }
        best
    }
}

/// One cubic of an [`Averaged`]: `cubic[0] + u·(cubic[1] + u·(cubic[2] + u·cubic[3]))` at
/// `origin + u`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Piece {
    origin: f64,
    cubic: [f64; 4],
}

/// A [`Staircase`]'s triangular-kernel average, as a piecewise cubic (see
/// [`Staircase::averaged`]).
#[derive(Clone, Debug)]
pub(super) struct Averaged {
    /// Ascending, without repeats.
    pub(super) breaks: Vec<f64>,
    /// One more than `breaks`: before the first, between each two, after the last.
    pieces: Vec<Piece>,
    cursor: Cursor,
}

impl Averaged {
    #[inline]
    pub(super) fn at(&self, s: f64) -> f64 {
        let p = &self.pieces[self.cursor.upper(&self.breaks, s)];
        let (u, c) = (s - p.origin, &p.cubic);
        c[0] + u * (c[1] + u * (c[2] + u * c[3]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tabulated_average_is_the_kernel_integral() {
        // Slopes, a flat, two jumps (one at the end) and a slope beyond the knots.
        let knots = [
            (0.0, 0.0),
            (1.0, 1.0),
            (1.0, 3.0),
            (1.7, 3.0),
            (2.5, 6.0),
            (2.5, 6.2),
            (4.0, 7.0),
            (4.0, 8.0),
        ];
        let end_slope = 0.7;
        // F itself on a stretch free of knots, from the knot interval holding `mid`.
        let f = |x: f64, mid: f64| -> f64 {
            let n = knots.len();
            if mid < knots[0].0 {
                return knots[0].1 + end_slope * (x - knots[0].0);
            }
            if mid >= knots[n - 1].0 {
                return knots[n - 1].1 + end_slope * (x - knots[n - 1].0);
            }
            let i = (0..n - 1)
                .find(|&i| knots[i].0 <= mid && mid < knots[i + 1].0)
                .unwrap();
            let (a, b) = (knots[i], knots[i + 1]);
            a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0)
        };
        // ∫ F(s + t)·(w − |t|)/w² dt over |t| ≤ w, by Simpson's rule between the knots and
        // the kernel's corners, where the integrand is a quadratic: exact.
        let average = |s: f64, w: f64| -> f64 {
            let mut cuts: Vec<f64> = knots.iter().map(|k| k.0 - s).collect();
            cuts.extend([-w, 0.0, w]);
            cuts.retain(|t| t.abs() <= w);
            cuts.sort_by(f64::total_cmp);
            let g = |t: f64, mid: f64| f(s + t, s + mid) * (w - t.abs()) / (w * w);
            cuts.windows(2)
                .filter(|c| c[1] > c[0])
                .map(|c| {
                    let m = 0.5 * (c[0] + c[1]);
                    (c[1] - c[0]) / 6.0 * (g(c[0], m) + 4.0 * g(m, m) + g(c[1], m))
                })
                .sum()
        };
        let staircase = Staircase::new(&knots, end_slope);
        // The tolerance is the rounding of B(s + w) − 2B(s) + B(s − w) over w², B ≈ 30.
        for w in [0.05, 0.3, 0.8] {
            let avg = staircase.averaged(w);
            let mut s = -2.0;
            while s < 6.0 {
                let (ours, theirs) = (avg.at(s), average(s, w));
                assert!(
                    (ours - theirs).abs() < 1e-10,
                    "w {w} s {s}: {ours} vs {theirs}"
                );
                s += 0.0137;
            }
            // Exactly on the breaks too.
            for &b in &avg.breaks {
                let (ours, theirs) = (avg.at(b), average(b, w));
                assert!(
                    (ours - theirs).abs() < 1e-10,
                    "w {w} at {b}: {ours} vs {theirs}"
                );
            }
        }
    }
}
