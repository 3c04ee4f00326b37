//! The G-code interpreter: modal state, motion and extrusion, into layers of polylines.

use nalgebra::Point2;

use super::super::{MAX_COORDINATE, MAX_GCODE_POINTS, MAX_POINTS, SAME_POINT, SpecimenError, mm};
use super::Unit;
use super::lex::{Token, Word, code, command_name, known_m, unsupported};
use crate::types::{Contour, Sliced, SlicedLayer};

mod arc;

/// A polyline being extruded: its points (metres), height and first line.
pub(super) struct Polyline {
    points: Vec<Point2<f64>>,
    z: f64,
    line: usize,
}

pub(super) struct Reader<'a> {
    origin: &'a str,
    uses_e: bool,
    unit: Unit,
    abs_xyz: bool,
    abs_e: bool,
    abs_ij: bool,
    /// X, Y, Z in metres; `None` when unknown (at the start or after homing).
    pos: [Option<f64>; 3],
    /// The line of the homing that made each axis unknown (`None`: since the start).
    lost_at: [Option<usize>; 3],
    /// E in metres of filament (or concrete), as the file counts it.
    e: f64,
    /// The feed rate in force, m/s.
    feed: Option<f64>,
    pump: bool,
    /// The last motion command (0..=3), which axis words alone repeat.
    modal: Option<u32>,
    current: Option<Polyline>,
    /// Z of the latest extrusion, to check that layers rise.
    last_z: Option<(f64, usize)>,
    layers: Vec<SlicedLayer>,
    /// The program end (`M2`, `M30`) that stopped the reading: its name and line, and how
    /// many command lines after it were not read.
    pub(super) ended: Option<(String, usize, usize)>,
    /// Extruded length (m) per feed rate (m/s), and the line of the first extrusion at it.
    feeds: Vec<(f64, f64, usize)>,
    /// Extruded length in all (m), for the feed rates' shares.
    extruded: f64,
    /// Ignored commands: name, why, lines.
    ignored: Vec<(String, &'static str, Vec<usize>)>,
    /// First lines of the polylines left out for having no extent.
    crumbs: Vec<usize>,
    /// How many moves extruded.
    moves: usize,
    /// Extruded points in all, and in the layer of the latest extrusion (whose Z is given).
    points: usize,
    layer_points: (f64, usize),
}

/// The words of one command: letter and value, in line order.
pub(super) type Params<'p> = &'p [Word];

/// A command word: its letter (`G`, `M`, `T`) and number.
pub(super) type Command = (u8, f64);

impl<'a> Reader<'a> {
    pub(super) fn new(origin: &'a str, uses_e: bool) -> Self {
        Reader {
            origin,
            uses_e,
            unit: Unit::Mm,
            abs_xyz: true,
            abs_e: true,
            abs_ij: false,
            pos: [None; 3],
            lost_at: [None; 3],
            e: 0.0,
            feed: None,
            pump: false,
            modal: None,
            current: None,
            last_z: None,
            layers: Vec::new(),
            ended: None,
            feeds: Vec::new(),
            extruded: 0.0,
            ignored: Vec::new(),
            crumbs: Vec::new(),
            moves: 0,
            points: 0,
            layer_points: (f64::NAN, 0),
        }
    }

    pub(super) fn syntax(&self, line: usize, reason: String) -> SpecimenError {
        SpecimenError::GcodeSyntax {
            origin: self.origin.to_owned(),
            line,
            reason,
        }
    }

    pub(super) fn unsupported(&self, line: usize, command: &str, reason: String) -> SpecimenError {
        SpecimenError::GcodeUnsupported {
            origin: self.origin.to_owned(),
            line,
            command: command.to_owned(),
            reason,
        }
    }

    pub(super) fn invalid(&self, line: usize, command: &str, reason: String) -> SpecimenError {
        SpecimenError::GcodeInvalid {
            origin: self.origin.to_owned(),
            line,
            command: command.to_owned(),
            reason,
        }
    }

    pub(super) fn ignore(&mut self, name: String, why: &'static str, line: usize) {
        match self.ignored.iter_mut().find(|(n, _, _)| *n == name) {
            Some((_, _, lines)) => lines.push(line),
            None => self.ignored.push((name, why, vec![line])),
        }
    }

    /// Splits a line into commands and runs them left to right.
    pub(super) fn block(&mut self, line: usize, tokens: &[Token]) -> Result<(), SpecimenError> {
        // A leading command of `None` holds the words before any command.
        let mut commands: Vec<(Option<Command>, Vec<Word>)> = Vec::new();
        for token in tokens {
            let w = match token {
                Token::Word(w) => w.clone(),
                Token::Macro(name) => {
                    self.end_polyline();
                    self.ignore(
                        name.clone(),
                        "a named command (macro); make sure it does not move the nozzle",
                        line,
                    );
                    continue;
                }
            };
            // T after a G or M code is its parameter (`M104 S200 T0`, `M204 T1250`), not a
            // tool change.
            let after_command = matches!(commands.last(), Some((Some(_), _)));
            match w.letter {
                b'N' => {}
                b'T' if after_command => {
                    if let Some((_, params)) = commands.last_mut() {
                        params.push(w);
                    }
                }
                b'G' | b'M' | b'T' => {
                    if let Some(reason) = w.bad {
                        return Err(self.syntax(line, reason));
                    }
                    let Some(v) = w.value else {
                        return Err(self
                            .syntax(line, format!("the word {} has no number", w.letter as char)));
                    };
                    commands.push((Some((w.letter, v)), Vec::new()));
                }
                _ => match commands.last_mut() {
                    Some((_, params)) => params.push(w),
                    None => commands.push((None, vec![w])),
                },
            }
        }
        for (command, params) in commands {
            match command {
                Some((letter, value)) => self.command(line, letter, value, &params)?,
                None => match self.modal {
                    Some(m) => self.motion(line, m, &command_name(b'G', f64::from(m)), &params)?,
                    None => {
                        return Err(self.syntax(
                            line,
                            "coordinates without a command (no G0/G1/G2/G3 before them)".to_owned(),
                        ));
                    }
                },
            }
        }
        Ok(())
    }

    /// One command word and its parameters: a `match` over the codes the reader knows, each arm
    /// a few lines, which is why it is long.
    pub(super) fn command(
        &mut self,
        line: usize,
        letter: u8,
        value: f64,
        params: Params,
    ) -> Result<(), SpecimenError> {
        let name = command_name(letter, value);
        if letter == b'T' {
            self.ignore(name, "tool selection", line);
            return Ok(());
        }
        let Some((letter, n)) = code(letter, value) else {
            return match letter {
                b'M' => {
                    self.ignore(name, "unknown M code, assumed not to move the nozzle", line);
                    Ok(())
                }
                _ => Err(self.unsupported(line, &name, "an unknown G code".to_owned())),
            };
        };
        let no_axes = |this: &Self| -> Result<(), SpecimenError> {
            match params.iter().find(|w| b"XYZIJKRABCUVW".contains(&w.letter)) {
                Some(w) => Err(this.unsupported(
                    line,
                    &name,
                    format!("the word {} does not belong here", w.letter as char),
                )),
                None => Ok(()),
            }
        };
        match (letter, n) {
            (b'G', 0 | 10 | 20 | 30) => {
                self.modal = Some(n / 10);
                self.motion(line, n / 10, &name, params)?;
            }
            (b'G', 170 | 940 | 400 | 490 | 690 | 800 | 900 | 910 | 200 | 210 | 901 | 911) => {
                no_axes(self)?;
                match n {
                    900 => (self.abs_xyz, self.abs_e) = (true, true),
                    910 => (self.abs_xyz, self.abs_e) = (false, false),
                    200 => self.unit = Unit::Inch,
                    210 => self.unit = Unit::Mm,
                    901 => self.abs_ij = true,
                    911 => self.abs_ij = false,
                    // G80 ends canned cycles in RS-274 but is mesh probing in Prusa firmware,
                    // which moves: the position is unknown after it either way.
                    800 => self.home(line, &[]),
                    _ => {}
                }
            }
            (b'G', 280 | 290) => {
                self.end_polyline();
                let axes: Vec<usize> = params
                    .iter()
                    .filter_map(|w| match w.letter {
                        b'X' => Some(0),
                        b'Y' => Some(1),
                        b'Z' => Some(2),
                        _ => None,
                    })
                    .collect();
                self.home(line, &axes);
            }
            (b'G', 920) => {
                if let Some(w) = params.iter().find(|w| b"XYZABCUVW".contains(&w.letter)) {
                    return Err(self.unsupported(
                        line,
                        &name,
                        format!(
                            "G92 {} would shift the path; only G92 E is supported",
                            w.letter as char
                        ),
                    ));
                }
                if let Some(e) = self.param(line, params, b'E')? {
                    self.e = self.unit.to_m(e);
                }
            }
            (b'G', 40) => self.ignore(name, "dwell", line),
            (b'G', 100 | 110) => {
                if params.iter().any(|w| matches!(w.letter, b'L' | b'P')) {
                    return Err(self.unsupported(
                        line,
                        &name,
                        "G10 L/P sets work or tool offsets, which shift the path".to_owned(),
                    ));
                }
                self.end_polyline();
                self.ignore(name, "firmware retraction", line);
            }
            // The machine stops here: nothing after it is printed, so nothing is read.
            (b'M', 20 | 300) => {
                self.end_polyline();
                self.ended.get_or_insert((name.clone(), line, 0));
                self.ignore(name, known_m(n).unwrap_or_default(), line);
            }
            (b'M', 820 | 830) => match self.uses_e {
                true => self.abs_e = n == 820,
                false => self.ignore(name, "E mode, unused: the file has no E words", line),
            },
            (b'M', 30 | 40 | 1010 | 50 | 1030) => match self.uses_e {
                true => self.ignore(name, "pump command, unused: the file extrudes by E", line),
                false => {
                    let on = matches!(n, 30 | 40 | 1010);
                    if !on {
                        self.end_polyline();
                    }
                    self.pump = on;
                }
            },
            (b'M', _) if unsupported(b'M', n).is_some() => {
                let reason = unsupported(b'M', n).unwrap_or_default().to_owned();
                return Err(self.unsupported(line, &name, reason));
            }
            (b'M', _) => match known_m(n) {
                Some(why) => self.ignore(name, why, line),
                None => self.ignore(name, "unknown M code, assumed not to move the nozzle", line),
            },
            _ => {
                let reason = unsupported(b'G', n).unwrap_or_default().to_owned();
                return Err(self.unsupported(line, &name, reason));
            }
        }
        Ok(())
    }

    /// Makes the named axes (all if none) unknown after homing or probing at `line`.
    pub(super) fn home(&mut self, line: usize, axes: &[usize]) {
        self.end_polyline();
        let all = [0, 1, 2];
        for &a in if axes.is_empty() { &all[..] } else { axes } {
            self.pos[a] = None;
            self.lost_at[a] = Some(line);
        }
    }

    /// The number of the word `letter`, if given; a word without a number or given twice is
    /// an error.
    pub(super) fn param(
        &self,
        line: usize,
        params: Params,
        letter: u8,
    ) -> Result<Option<f64>, SpecimenError> {
        let mut found = params.iter().filter(|w| w.letter == letter);
        let Some(w) = found.next() else {
            return Ok(None);
        };
        if found.next().is_some() {
            return Err(self.syntax(line, format!("the word {} is given twice", letter as char)));
        }
        if let Some(reason) = &w.bad {
            return Err(self.syntax(line, reason.clone()));
        }
        match w.value {
            Some(v) => Ok(Some(v)),
            None => Err(self.syntax(line, format!("the word {} has no number", letter as char))),
        }
    }

    /// A length word converted to metres and checked against [`MAX_COORDINATE`].
    pub(super) fn length(
        &self,
        line: usize,
        name: &str,
        params: Params,
        letter: u8,
    ) -> Result<Option<f64>, SpecimenError> {
        match self.param(line, params, letter)? {
            Some(v) => Ok(Some(self.in_range(
                line,
                name,
                letter,
                self.unit.to_m(v),
            )?)),
            None => Ok(None),
        }
    }

    pub(super) fn in_range(
        &self,
        line: usize,
        name: &str,
        letter: u8,
        v: f64,
    ) -> Result<f64, SpecimenError> {
        if v.is_finite() && v.abs() <= MAX_COORDINATE {
            Ok(v)
        } else {
            Err(self.invalid(
                line,
                name,
                format!(
                    "{} = {v:e} m is not finite or beyond ±{MAX_COORDINATE} m",
                    letter as char
                ),
            ))
        }
    }

    /// A `G0`..`G3` move (`kind` 0..=3).
    ///
    /// Long because a move is read in one order that the file's semantics fix: the modal
    /// state, the target of each axis (absolute or relative, units, unknown after homing),
    /// the feed, the extrusion, then the points; each step uses the ones before.
    pub(super) fn motion(
        &mut self,
        line: usize,
        kind: u32,
        name: &str,
        params: Params,
    ) -> Result<(), SpecimenError> {
        let arc = kind >= 2;
        let allowed: &[u8] = if arc { b"XYZEFSIJRP" } else { b"XYZEFS" };
        if let Some(w) = params.iter().find(|w| !allowed.contains(&w.letter)) {
            return Err(self.unsupported(
                line,
                name,
                match w.letter {
                    b'A' | b'B' | b'C' | b'U' | b'V' | b'W' => {
                        format!(
                            "axis {} would turn or move the nozzle off XYZ",
                            w.letter as char
                        )
                    }
                    b'K' => "K is a Z offset, which has no meaning for an arc in the XY plane"
                        .to_owned(),
                    l => format!("the word {} on a move", l as char),
                },
            ));
        }
        if let Some(f) = self.param(line, params, b'F')? {
            let feed = self.unit.to_m(f) / 60.0;
            if !(feed.is_finite() && feed > 0.0) {
                return Err(self.invalid(
                    line,
                    name,
                    format!("the feed rate F{f} is not positive"),
                ));
            }
            self.feed = Some(feed);
        }
        // Target X, Y, Z, and which axes move (a relative move of an unknown axis moves too).
        let mut target = self.pos;
        let mut moved = [false; 3];
        for (a, letter) in [b'X', b'Y', b'Z'].into_iter().enumerate() {
            if let Some(v) = self.length(line, name, params, letter)? {
                moved[a] = if self.abs_xyz {
                    Some(v) != self.pos[a]
                } else {
                    v != 0.0
                };
                target[a] = if self.abs_xyz {
                    Some(v)
                } else {
                    match self.pos[a] {
                        Some(p) => Some(self.in_range(line, name, letter, p + v)?),
                        None => None,
                    }
                };
            }
        }
        let new_e = match self.param(line, params, b'E')? {
            Some(v) => {
                let v = self.unit.to_m(v);
                let e = if self.abs_e { v } else { self.e + v };
                if !e.is_finite() {
                    return Err(self.invalid(line, name, "E is not finite".to_owned()));
                }
                e
            }
            None => self.e,
        };
        let moves_xy = moved[0] || moved[1];
        let z_changes = moved[2];
        if arc && z_changes {
            return Err(self.unsupported(
                line,
                name,
                "a helical arc (Z changes during the arc)".to_owned(),
            ));
        }
        let arc_given = arc
            && params
                .iter()
                .any(|w| matches!(w.letter, b'I' | b'J' | b'R'));
        if arc && !arc_given {
            return Err(self.invalid(line, name, "an arc needs I/J or R".to_owned()));
        }
        if let Some(p) = self.param(line, params, b'P')? {
            if p != 1.0 {
                return Err(self.unsupported(
                    line,
                    name,
                    format!("P{p}: only single-turn arcs are supported"),
                ));
            }
        }
        // An arc moves even when it ends where it starts (a full circle).
        let moves = moves_xy || arc;
        let extruding = kind != 0
            && moves
            && if self.uses_e {
                new_e > self.e
            } else {
                self.pump
            };
        if kind == 0 && moves && self.uses_e && new_e > self.e {
            // Marlin runs G0 as G1: a file written for it would lose this wall unnoticed.
            self.ignore(
                "G0 with E rising".to_owned(),
                "G0 is travel here, never extrusion (Marlin would print it as G1)",
                line,
            );
        }
        if !extruding {
            if moves || z_changes || new_e != self.e {
                self.end_polyline();
            }
            if arc && self.pos[0].is_some() && self.pos[1].is_some() {
                // Check the arc even when travelling: a broken arc is a broken file.
                self.arc_points(line, name, params, &target, kind == 3)?;
            }
            self.pos = target;
            self.e = new_e;
            return Ok(());
        }
        self.moves += 1;
        let [Some(x0), Some(y0), Some(z0)] = self.pos else {
            return Err(self.unknown(line, name, &self.pos));
        };
        let [Some(x1), Some(y1), Some(z1)] = target else {
            return Err(self.unknown(line, name, &target));
        };
        if z1 != z0 {
            return Err(self.unsupported(
                line,
                name,
                format!(
                    "Z changes during an extruding move ({} → {} mm): spiral (vase) mode \
                     is not supported",
                    mm(z0),
                    mm(z1)
                ),
            ));
        }
        let start = Point2::new(x0, y0);
        let points = if arc {
            self.arc_points(line, name, params, &target, kind == 3)?
        } else {
            vec![Point2::new(x1, y1)]
        };
        if self.current.is_none() {
            if z0 <= 0.0 {
                return Err(self.invalid(
                    line,
                    name,
                    format!("extrusion at Z = {} mm, at or below the floor", mm(z0)),
                ));
            }
            if let Some((prev, prev_line)) = self.last_z {
                if z0 < prev - SAME_POINT {
                    return Err(self.invalid(
                        line,
                        name,
                        format!(
                            "extrusion at Z = {} mm, below the previous layer's Z = {} mm \
                             (line {prev_line}): layers must rise",
                            mm(z0),
                            mm(prev)
                        ),
                    ));
                }
            }
            if self.last_z.is_none_or(|(prev, _)| z0 > prev + SAME_POINT) {
                self.last_z = Some((z0, line));
            }
            self.current = Some(Polyline {
                points: vec![start],
                z: z0,
                line,
            });
        }
        let mut length = 0.0;
        let mut last = start;
        for p in &points {
            length += (p - last).norm();
            last = *p;
        }
        if let Some(c) = self.current.as_mut() {
            self.points += points.len();
            if (self.layer_points.0 - c.z).abs() <= SAME_POINT {
                self.layer_points.1 += points.len();
            } else {
                self.layer_points = (c.z, points.len() + 1);
            }
            c.points.extend(points);
        }
        self.check_points(line)?;
        self.extruded += length;
        if let Some(feed) = self.feed {
            match self.feeds.iter_mut().find(|(f, ..)| *f == feed) {
                Some((_, l, _)) => *l += length,
                None => self.feeds.push((feed, length, line)),
            }
        }
        self.pos = target;
        self.e = new_e;
        Ok(())
    }

    /// The error for extruding from or to a position with an unknown axis.
    pub(super) fn unknown(&self, line: usize, name: &str, pos: &[Option<f64>; 3]) -> SpecimenError {
        let axis = pos.iter().position(Option::is_none).unwrap_or(0);
        let since = match self.lost_at[axis] {
            Some(l) => format!("since the homing or probing at line {l}"),
            None => "since the start of the file".to_owned(),
        };
        self.invalid(
            line,
            name,
            format!(
                "extrudes with {} unknown ({since}): move to an absolute position first",
                ["X", "Y", "Z"][axis]
            ),
        )
    }

    /// Refuses a file past [`MAX_GCODE_POINTS`], or a layer past [`MAX_POINTS`].
    pub(super) fn check_points(&self, line: usize) -> Result<(), SpecimenError> {
        let (what, why) = if self.points > MAX_GCODE_POINTS {
            (
                format!("more than {MAX_GCODE_POINTS} extruded points in the file"),
                "a 300 m print at a point every 0.1 mm, a slicer's finest, is 3 million",
            )
        } else if self.layer_points.1 > MAX_POINTS {
            (
                format!(
                    "more than {MAX_POINTS} extruded points in the layer at Z = {} mm",
                    mm(self.layer_points.0)
                ),
                "that is a point every 0.5 mm along 100 m of wall",
            )
        } else {
            return Ok(());
        };
        Err(SpecimenError::Limit {
            origin: self.origin.to_owned(),
            place: Some(format!("line {line}")),
            what,
            why,
        })
    }

    /// Ends the current polyline, if any: into a contour of its layer (left out if it has no
    /// extent).
    pub(super) fn end_polyline(&mut self) {
        let Some(poly) = self.current.take() else {
            return;
        };
        let mut points: Vec<Point2<f64>> = Vec::with_capacity(poly.points.len());
        for p in poly.points {
            if points.last().is_none_or(|l| (p - l).norm() > SAME_POINT) {
                points.push(p);
            }
        }
        if points.len() < 2 {
            self.crumbs.push(poly.line);
            return;
        }
        let contour = Contour {
            points,
            closed: false,
        };
        match self.layers.last_mut() {
            Some(layer) if (layer.z - poly.z).abs() <= SAME_POINT => {
                layer.contours.push(contour);
                layer.lines.push(poly.line);
            }
            _ => self.layers.push(SlicedLayer {
                z: poly.z,
                contours: vec![contour],
                lines: vec![poly.line],
            }),
        }
    }

    pub(super) fn finish(mut self, text: &str, blocks: usize) -> Result<Sliced, SpecimenError> {
        if self.layers.is_empty() {
            let detail = if text.trim().is_empty() {
                "the file is empty".to_owned()
            } else if blocks == 0 {
                "the file holds only comments".to_owned()
            } else if self.moves > 0 {
                format!(
                    "all {} extruded paths have no extent (every point within 1 µm of the \
                     first)",
                    self.crumbs.len()
                )
            } else if self.uses_e {
                "no G1/G2/G3 moves in XY while E increases".to_owned()
            } else {
                "no E words, and no G1/G2/G3 moves in XY while the pump is on (M3/M4 or M101, \
                 until M5 or M103)"
                    .to_owned()
            };
            return Err(SpecimenError::NoExtrusion {
                origin: self.origin.to_owned(),
                detail,
            });
        }
        let mut warnings: Vec<String> = self
            .ignored
            .iter()
            .map(|(name, why, lines)| {
                let more = match lines.len() {
                    1 => String::new(),
                    n => format!(", and {} more", n - 1),
                };
                format!("{name} (line {}{more}): ignored: {why}", lines[0])
            })
            .collect();
        if let Some((name, line, unread)) = &self.ended
            && *unread > 0
        {
            warnings.push(format!(
                "{name} (line {line}) ends the program: the {unread} command line(s) after it \
                 are not read"
            ));
        }
        if !self.crumbs.is_empty() {
            let lines: Vec<String> = self.crumbs.iter().take(5).map(usize::to_string).collect();
            let more = if self.crumbs.len() > 5 { ", …" } else { "" };
            warnings.push(format!(
                "{} extruded path(s) without extent (under 1 µm) left out (line {}{more})",
                self.crumbs.len(),
                lines.join(", ")
            ));
        }
        // Largest share first; ties keep file order.
        self.feeds
            .sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap_or(std::cmp::Ordering::Equal));
        let feed_rate = self.feeds.first().map(|f| f.0);
        let feed_rate_line = self.feeds.first().map(|f| f.2);
        if self.feeds.len() > 1 {
            let lo = self.feeds.iter().map(|f| f.0).fold(f64::INFINITY, f64::min);
            let hi = self.feeds.iter().map(|f| f.0).fold(0.0, f64::max);
            let (f, l, _) = self.feeds[0];
            warnings.push(format!(
                "{} extrusion feed rates from {lo:.4} to {hi:.4} m/s; taking {f:.4} m/s, which \
                 covers {:.0}% of the extruded length",
                self.feeds.len(),
                100.0 * l / self.extruded.max(f64::MIN_POSITIVE)
            ));
        }
        Ok(Sliced {
            layers: self.layers,
            feed_rate,
            feed_rate_line,
            warnings,
        })
    }
}
