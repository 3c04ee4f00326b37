//! The floor file: a header `x,y,z`, then one point a line, world metres, in any order, that
//! together make a regular grid (every x of the grid with every y, each once, evenly spaced).

use std::path::Path;

use super::{Floor, FloorError};

/// Largest floor file, bytes: a 1,000 × 1,000 grid at full precision is under 64 MiB.
const MAX_BYTES: u64 = 64 << 20;

/// Largest grid, points.
const MAX_POINTS: usize = 1_000_000;

/// Largest magnitude of a coordinate, m: a site, not a planet.
const MAX_COORD: f64 = 1e4;

/// How far a coordinate may stray from its grid line, m: the rounding of a file written to
/// the micrometre (each value, and the ends the spacing is taken from, half a micrometre off),
/// not a different grid.
const SNAP: f64 = 2e-6;

/// Reads the floor at `path`.
pub fn read_floor(path: &Path) -> Result<Floor, FloorError> {
    let bytes = crate::input::read_limited(path, MAX_BYTES).map_err(|source| FloorError::Read {
        file: path.display().to_string(),
        source,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| FloorError::Format {
        file: path.display().to_string(),
        line: 1 + e.as_bytes()[..e.utf8_error().valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count(),
        message: "not UTF-8 text".into(),
    })?;
    parse_floor(&text, &path.display().to_string())
}

/// Parses a floor file's text; `file` names it in errors.
pub fn parse_floor(text: &str, file: &str) -> Result<Floor, FloorError> {
    // Spreadsheets start a UTF-8 CSV with a byte-order mark.
    let text = text.strip_prefix('\u{FEFF}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty());
    let Some((n, head)) = lines.next() else {
        return Err(format_error(
            file,
            1,
            "the file is empty: expected the header `x,y,z`".into(),
        ));
    };
    let names: Vec<String> = head.split(',').map(|c| c.trim().to_lowercase()).collect();
    if names != ["x", "y", "z"] {
        return Err(format_error(
            file,
            n,
            format!("expected the header `x,y,z`, found `{head}`"),
        ));
    }
    let mut points: Vec<(usize, [f64; 3])> = Vec::new();
    for (n, line) in lines {
        if points.len() == MAX_POINTS {
            return Err(format_error(
                file,
                n,
                format!("more than {MAX_POINTS} points"),
            ));
        }
        points.push((n, point(line).map_err(|m| format_error(file, n, m))?));
    }
    grid(&points, file)
}

fn format_error(file: &str, line: usize, message: String) -> FloorError {
    FloorError::Format {
        file: file.to_owned(),
        line,
        message,
    }
}

/// One line's point, or what is wrong with it.
fn point(line: &str) -> Result<[f64; 3], String> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != 3 {
        return Err(format!("expected 3 fields x,y,z, found {}", fields.len()));
    }
    let mut p = [0.0; 3];
    for (k, (v, name)) in p.iter_mut().zip(["x", "y", "z"]).enumerate() {
        let x: f64 = fields[k]
            .parse()
            .map_err(|_| format!("`{name}` is not a number: `{}`", fields[k]))?;
        if !x.is_finite() || x.abs() > MAX_COORD {
            return Err(format!(
                "`{name}` must be finite and within ±{MAX_COORD} m: `{}`",
                fields[k]
            ));
        }
        *v = x;
    }
    Ok(p)
}

/// The grid the points (each with its line) make, or why they make none: each on a node of
/// evenly spaced lines, once, every node covered.
fn grid(points: &[(usize, [f64; 3])], file: &str) -> Result<Floor, FloorError> {
    let irregular = |message: String| FloorError::Irregular {
        file: file.to_owned(),
        message,
    };
    let xs = axis(points.iter().map(|&(n, p)| (p[0], n)), "x").map_err(&irregular)?;
    let ys = axis(points.iter().map(|&(n, p)| (p[1], n)), "y").map_err(&irregular)?;
    if xs.count < 2 || ys.count < 2 {
        return Err(FloorError::TooSmall {
            file: file.to_owned(),
            nx: xs.count,
            ny: ys.count,
        });
    }
    let mut at: Vec<Option<usize>> = vec![None; xs.count * ys.count];
    let mut z = vec![0.0; at.len()];
    for &(n, [x, y, h]) in points {
        let (i, j) = (xs.index(x), ys.index(y));
        let k = j * xs.count + i;
        if let Some(first) = at[k] {
            return Err(FloorError::Duplicate {
                file: file.to_owned(),
                line: n,
                first,
                x,
                y,
            });
        }
        at[k] = Some(n);
        z[k] = h;
    }
    if let Some(k) = at.iter().position(Option::is_none) {
        let (i, j) = (k % xs.count, k / xs.count);
        return Err(irregular(format!(
            "no point at x = {}, y = {} (a {} × {} grid needs every x with every y)",
            xs.start + i as f64 * xs.step,
            ys.start + j as f64 * ys.step,
            xs.count,
            ys.count
        )));
    }
    Ok(Floor {
        file: file.to_owned(),
        x0: xs.start,
        dx: xs.step,
        nx: xs.count,
        y0: ys.start,
        dy: ys.step,
        ny: ys.count,
        z,
    })
}

/// The evenly spaced values of one coordinate.
struct Axis {
    start: f64,
    step: f64,
    count: usize,
}

impl Axis {
    fn index(&self, v: f64) -> usize {
        (((v - self.start) / self.step).round().max(0.0) as usize).min(self.count - 1)
    }
}

/// The grid lines of coordinate `name` from every point's value and line, or why they are
/// not evenly spaced (naming the first line with the value out of place).
fn axis(values: impl Iterator<Item = (f64, usize)>, name: &str) -> Result<Axis, String> {
    let mut v: Vec<(f64, usize)> = values.collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let (Some(&(lo, _)), Some(&(hi, _))) = (v.first(), v.last()) else {
        return Ok(Axis {
            start: 0.0,
            step: 1.0,
            count: 0,
        });
    };
    // Distinct values, those within a micrometre of the last kept taken as equal.
    v.dedup_by(|b, a| b.0 - a.0 <= 1e-6);
    if v.len() < 2 {
        return Ok(Axis {
            start: lo,
            step: 1.0,
            count: v.len(),
        });
    }
    let step = (hi - lo) / (v.len() - 1) as f64;
    for (i, &(x, n)) in v.iter().enumerate() {
        let want = lo + i as f64 * step;
        if (x - want).abs() > SNAP {
            return Err(format!(
                "the {name} values are not evenly spaced: {x} (line {n}) where {want} was \
                 expected (spacing {step})"
            ));
        }
    }
    Ok(Axis {
        start: lo,
        step,
        count: v.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(f: impl Fn(f64, f64) -> f64) -> String {
        let mut s = String::from("x,y,z\n");
        for j in 0..4 {
            for i in 0..3 {
                let (x, y) = (0.5 * i as f64 - 1.0, 0.25 * j as f64);
                s += &format!("{x},{y},{}\n", f(x, y));
            }
        }
        s
    }

    #[test]
    fn a_regular_grid_in_any_order_reads() {
        let text = grid(|x, y| 0.1 * x - 0.2 * y);
        let mut lines: Vec<&str> = text.lines().collect();
        lines[1..].reverse();
        let f = parse_floor(&lines.join("\n"), "f.csv").unwrap();
        assert_eq!((f.nx, f.ny), (3, 4));
        assert!((f.height(-0.3, 0.6).unwrap() - (-0.03 - 0.12)).abs() < 1e-12);
    }

    /// A spreadsheet's file: a byte-order mark, and a spacing of 1/120 m written to the
    /// micrometre (the rounding puts points up to 0.5 µm off their lines); 5 µm off is a
    /// different grid.
    #[test]
    fn a_spreadsheet_s_rounded_grid_reads() {
        let mut text = String::from("\u{FEFF}x,y,z\n");
        for i in 0..5 {
            for j in 0..3 {
                text += &format!(
                    "{:.6},{:.6},0\n",
                    f64::from(i) / 120.0,
                    f64::from(j) / 120.0
                );
            }
        }
        let f = parse_floor(&text, "f.csv").unwrap();
        assert_eq!((f.nx, f.ny), (5, 3));
        let off = text.replacen("0.016667,0.000000", "0.016672,0.000000", 1);
        let e = parse_floor(&off, "f.csv").unwrap_err().to_string();
        assert!(e.contains("the x values are not evenly spaced"), "{e}");
    }

    #[test]
    fn bad_grids_are_refused_with_file_and_line() {
        let good = grid(|_, _| 0.0);
        let cases: [(String, &str); 6] = [
            (
                good.replace("x,y,z", "x,y,h"),
                "f.csv line 1: expected the header",
            ),
            (
                good.replacen("0,0", "0,NaN", 1),
                "line 2: `z` must be finite",
            ),
            (good.clone() + "-1,0,0.5\n", "line 14 repeats the point"),
            (
                good.lines()
                    .filter(|l| !l.starts_with("0,0.5"))
                    .collect::<Vec<_>>()
                    .join("\n"),
                "no point at x = 0, y = 0.5",
            ),
            (
                good.replace("0.75,", "0.8,"),
                "not evenly spaced: 0.25 (line 5) where",
            ),
            ("x,y,z\n0,0,0\n1,0,0\n".into(), "at least 2 × 2"),
        ];
        for (text, want) in cases {
            let e = parse_floor(&text, "f.csv").unwrap_err().to_string();
            assert!(e.contains(want), "{e} ∌ {want}");
        }
    }
}
