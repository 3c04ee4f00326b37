//! The searched base path's corridor in `--plot` (issue 21, part 6): read back from the SVG
//! with roxmltree, its world coordinates recovered from the figure's own tick labels, the
//! break drawn where the error names it, and a path found drawn where the base drives in the
//! trajectory file.

use std::path::Path;

use crate::common::{Scratch, plan_ok, pwm_plan};

const NOTCH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/notch.svg");
const TWO_COLUMNS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/slicers/inkscape/two-columns.plain.svg"
);

/// What the test reads off the corridor figure: a map from pixels to world metres and the
/// elements drawn in a colour.
struct Figure {
    text: String,
    /// world = a + b · pixel, for x and for y.
    x: (f64, f64),
    y: (f64, f64),
}

/// Least-squares line through `(pixel, value)` pairs: (a, b) with value = a + b · pixel.
fn fit(pairs: &[(f64, f64)]) -> (f64, f64) {
    assert!(pairs.len() >= 3, "too few tick labels: {pairs:?}");
    let n = pairs.len() as f64;
    let (mx, my) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pairs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pairs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let b = sxy / sxx;
    // Every label on the line: the ticks are evenly spaced in both units.
    for p in pairs {
        assert!(
            (my + b * (p.0 - mx) - p.1).abs() < b.abs(),
            "{p:?} off the axis"
        );
    }
    (my - b * mx, b)
}

impl Figure {
    fn read(path: &Path) -> Figure {
        let text = std::fs::read_to_string(path).unwrap();
        usvg::Tree::from_str(&text, &usvg::Options::default())
            .unwrap_or_else(|e| panic!("{}: usvg refuses it: {e}", path.display()));
        let doc = roxmltree::Document::parse(&text).unwrap();
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for n in doc.descendants().filter(|n| n.has_tag_name("text")) {
            let Some(v) = n.text().and_then(|t| t.trim().parse::<f64>().ok()) else {
                continue;
            };
            let at = |a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
            match n.attribute("text-anchor") {
                // The x axis's labels are centred under their tick, the y axis's end at it.
                Some("middle") if n.attribute("transform").is_none() => xs.push((at("x"), v)),
                Some("end") => ys.push((at("y"), v)),
                _ => {}
            }
        }
        Figure {
            x: fit(&xs),
            y: fit(&ys),
            text,
        }
    }

    fn world(&self, px: f64, py: f64) -> [f64; 2] {
        [self.x.0 + self.x.1 * px, self.y.0 + self.y.1 * py]
    }

    /// Every element `tag` whose `attr` is `value`, with its attributes.
    fn elements(&self, tag: &str, attr: &str, value: &str) -> Vec<Vec<(String, String)>> {
        let doc = roxmltree::Document::parse(&self.text).unwrap();
        doc.descendants()
            .filter(|n| n.has_tag_name(tag) && n.attribute(attr) == Some(value))
            .map(|n| {
                n.attributes()
                    .map(|a| (a.name().to_string(), a.value().to_string()))
                    .collect()
            })
            .collect()
    }

    /// The world points of every `<polyline>` stroked `colour`.
    fn polylines(&self, colour: &str) -> Vec<Vec<[f64; 2]>> {
        self.elements("polyline", "stroke", colour)
            .iter()
            .map(|a| {
                let points = &a.iter().find(|(k, _)| k == "points").unwrap().1;
                points
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        self.world(x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect()
            })
            .collect()
    }
}

fn attr(a: &[(String, String)], name: &str) -> f64 {
    a.iter()
        .find(|(k, _)| k == name)
        .unwrap()
        .1
        .parse()
        .unwrap()
}

/// The numbers after `key` in `text`: "(x, y)" or "x m".
fn numbers_after(text: &str, key: &str) -> Vec<f64> {
    numbers(text, key, 2)
}

/// The `n` numbers after `key` in `text`.
fn numbers(text: &str, key: &str, n: usize) -> Vec<f64> {
    let rest = &text[text
        .find(key)
        .unwrap_or_else(|| panic!("no {key:?} in {text}"))
        + key.len()..];
    rest.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter(|t| !t.is_empty())
        .take(n)
        .map(|t| t.parse().unwrap())
        .collect()
}

/// The message of `pwm-plan SPECIMEN ARGS` run in `s`, refused as infeasible, its corridor
/// plotted into `plots`.
fn refused(s: &Scratch, specimen: &str, args: &[&str]) -> String {
    let out = pwm_plan(s.dir.path())
        .arg(specimen)
        .args(args)
        .args(["--no-speed-search", "-q", "--plot", "plots"])
        .assert()
        .code(5);
    String::from_utf8_lossy(&out.get_output().stderr).to_string()
}

#[test]
fn the_notch_refused_draws_its_corridor_broken_where_the_error_says() {
    let s = Scratch::new();
    let args = ["--layers", "2", "--rate", "20", "--base-path", "search"];
    let err = refused(&s, NOTCH, &args);
    // The error names the stretch, the layers and what binds.
    assert!(err.contains("contour 0 (on layers 0 to 1)"), "{err}");
    assert!(err.contains("footprint:"), "{err}");
    assert!(
        err.contains("plotted the searched base path's corridor"),
        "{err}"
    );
    let nozzle = numbers_after(&err, "nozzle at (");
    let stretch = numbers_after(&err, "(none from ");
    // Nothing but the corridor: the plan failed.
    assert!(!s.path("plots/top-view.svg").exists());
    let fig = Figure::read(&s.path("plots/corridor.svg"));
    // The break's ring, at the nozzle the error names.
    let rings = fig.elements("circle", "stroke", "#C800A0");
    let ring = rings
        .iter()
        .find(|a| attr(a, "r") == 12.0)
        .expect("a ring where the search breaks");
    let at = fig.world(attr(ring, "cx"), attr(ring, "cy"));
    let off = (at[0] - nozzle[0]).hypot(at[1] - nozzle[1]);
    assert!(off < 0.015, "ring at {at:?}, the error says {nozzle:?}");
    // The stretch drawn over the contour as long as the error's.
    let lines = fig.polylines("#C800A0");
    assert_eq!(lines.len(), 1, "one stretch, its legend a ring");
    let drawn: f64 = lines[0]
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    let named = stretch[1] - stretch[0];
    assert!(
        (drawn - named).abs() < 0.05,
        "drawn {drawn} m, named {named} m"
    );
    // On the notch's walls: the slot's sides x = 1.05 and 1.55 m and its floor y = -0.5 m.
    for p in &lines[0] {
        let d = [(p[0] - 1.05).abs(), (p[0] - 1.55).abs(), (p[1] + 0.5).abs()];
        assert!(d.iter().any(|&d| d < 0.01), "{p:?} off the slot");
    }
    // The legend names the three bindings' cells.
    for key in [
        "not reached by the arm",
        "reached, but the footprint",
        "admissible",
    ] {
        assert!(fig.text.contains(key), "no {key}");
    }
}

/// The texts of the figure, each trimmed.
fn texts(fig: &Figure) -> Vec<String> {
    let doc = roxmltree::Document::parse(&fig.text).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text().map(|t| t.trim().to_string()))
        .collect()
}

#[test]
fn a_refused_search_draws_the_candidate_whose_failure_is_reported() {
    // Too fast for the base's turning limit: every candidate of the search builds its path
    // and fails a check, the widest margin's latest; the search's first is not the one.
    let s = Scratch::new();
    let args = ["--layers", "1", "--rate", "20", "--speed", "0.45"];
    let err = refused(
        &s,
        TWO_COLUMNS,
        &[&args[..], &["--base-path", "search"]].concat(),
    );
    assert!(err.contains("base acceleration limit"), "{err}");
    let nozzle = numbers_after(&err, "nozzle at (");
    let t = numbers(&err, "t = ", 1)[0];
    let fig = Figure::read(&s.path("plots/corridor.svg"));
    // A failed check, not a break: no ring, a cross at the nozzle the error names.
    assert!(fig.elements("circle", "stroke", "#C800A0").is_empty());
    let lines = fig.polylines("#C800A0");
    let arms: Vec<_> = lines
        .iter()
        .filter(|l| l.len() == 2)
        .map(|l| ([0.5 * (l[0][0] + l[1][0]), 0.5 * (l[0][1] + l[1][1])], l))
        .collect();
    // The legend's cross is half the chart's: the chart's arms are the longer two.
    let longest = arms
        .iter()
        .map(|(_, l)| (l[1][0] - l[0][0]).hypot(l[1][1] - l[0][1]))
        .fold(0.0, f64::max);
    let chart: Vec<_> = arms
        .iter()
        .filter(|(_, l)| (l[1][0] - l[0][0]).hypot(l[1][1] - l[0][1]) > 0.75 * longest)
        .collect();
    assert_eq!(chart.len(), 2, "a cross of two arms: {lines:?}");
    for (at, _) in &chart {
        let off = (at[0] - nozzle[0]).hypot(at[1] - nozzle[1]);
        assert!(off < 0.015, "cross at {at:?}, the error says {nozzle:?}");
    }
    // The candidate the message names, in the title: not the search's first.
    let number = numbers(&err, "corridor (candidate ", 1)[0];
    assert!(number > 1.0, "the search's first failed furthest: {err}");
    let written = texts(&fig);
    assert!(
        written[0].ends_with(&format!("corridor, candidate {number}")),
        "title {:?}",
        written[0]
    );
    // The error below the chart, with the time it names.
    let notes = written.join(" ");
    assert!(
        notes.contains(&format!("candidate {number} fails:")),
        "{notes}"
    );
    assert!(notes.contains(&format!("t = {t:.3} s")), "{notes}");
    // Under `auto` the ring's failure is the one reported; the figure says whose it shows.
    let err = refused(&s, TWO_COLUMNS, &args);
    assert!(err.contains("start of the print"), "{err}");
    assert!(err.contains(&format!("(candidate {number})")), "{err}");
    let fig = Figure::read(&s.path("plots/corridor.svg"));
    let notes = texts(&fig).join(" ");
    assert!(notes.contains(&format!("t = {t:.3} s")), "{notes}");
    assert!(notes.contains("the ring's is the one reported"), "{notes}");
}

#[test]
fn a_searched_plan_draws_its_corridor_and_the_path_the_base_drives() {
    let s = Scratch::new();
    let (csv, report) = plan_ok(
        &s,
        Path::new(TWO_COLUMNS),
        &[
            "--layers",
            "1",
            "--rate",
            "20",
            "--base-path",
            "search",
            "--plot",
            "plots",
        ],
    );
    assert_eq!(report["plan"]["base_path"], "search");
    let fig = Figure::read(&s.path("plots/corridor.svg"));
    assert!(
        fig.elements("circle", "stroke", "#C800A0").is_empty(),
        "no break"
    );
    // Every point of the smoothed path drawn is where the trajectory's base goes.
    let base: Vec<[f64; 2]> = {
        let (x, y) = (csv.col("base_x"), csv.col("base_y"));
        (0..csv.len()).map(|i| [x[i], y[i]]).collect()
    };
    // (The legend's key is a line of two points.)
    let paths: Vec<_> = fig
        .polylines("#00AAC8")
        .into_iter()
        .filter(|p| p.len() > 2)
        .collect();
    assert_eq!(paths.len(), 2, "one path per column");
    for p in paths.iter().flatten() {
        let d = base
            .iter()
            .map(|b| (b[0] - p[0]).hypot(b[1] - p[1]))
            .fold(f64::INFINITY, f64::min);
        assert!(d < 0.02, "drawn path at {p:?} is {d} m from the base's");
    }
}
