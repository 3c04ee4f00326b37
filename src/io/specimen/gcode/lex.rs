//! The G-code lexer: a line into words, and what each command code means to the reader.

/// One word of a line: an upper-case letter and its number, if it has one.
///
/// A number that does not parse is kept as `bad` (the reason) and is an error only where the
/// word is used: `M115 U3.13.0` (a firmware version) is harmless, `G1 X1.2.3` is not.
#[derive(Debug, Clone)]
pub(super) struct Word {
    pub(super) letter: u8,
    pub(super) value: Option<f64>,
    pub(super) bad: Option<String>,
}

#[derive(Debug, Clone)]
pub(super) enum Token {
    Word(Word),
    /// A named command (a Klipper macro): the name, upper-cased.
    Macro(String),
}

/// `M` codes whose rest of line is free text (messages, SD file names), not words.
pub(super) const TEXT_M_CODES: [f64; 6] = [23.0, 28.0, 30.0, 32.0, 117.0, 118.0];

/// Splits one line into words; the error is the reason, without the place.
pub(super) fn tokenize(line: &str) -> Result<Vec<Token>, String> {
    let b = line.as_bytes();
    let mut i = 0;
    let skip_ws = |i: &mut usize| {
        while *i < b.len() && matches!(b[*i], b' ' | b'\t' | b'\r') {
            *i += 1;
        }
    };
    skip_ws(&mut i);
    if b.get(i) == Some(&b'%') {
        return Ok(Vec::new());
    }
    if b.get(i).is_some_and(u8::is_ascii_alphabetic)
        && b.get(i + 1)
            .is_some_and(|c| c.is_ascii_alphabetic() || *c == b'_')
    {
        let start = i;
        while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
            i += 1;
        }
        return Ok(vec![Token::Macro(line[start..i].to_ascii_uppercase())]);
    }
    let mut words = Vec::new();
    loop {
        skip_ws(&mut i);
        let Some(&c) = b.get(i) else { break };
        match c {
            b';' => break,
            b'(' => match line[i..].find(')') {
                Some(end) => i += end + 1,
                None => return Err("a comment \"(\" is not closed on its line".to_owned()),
            },
            b'"' => match line[i + 1..].find('"') {
                Some(end) => i += end + 2,
                None => return Err("a string '\"' is not closed on its line".to_owned()),
            },
            b'*' => {
                let digits = b[i + 1..].iter().take_while(|c| c.is_ascii_digit()).count();
                if digits == 0 {
                    return Err("a checksum \"*\" without a number".to_owned());
                }
                i += 1 + digits;
                skip_ws(&mut i);
                if i < b.len() && b[i] != b';' {
                    return Err("text after the checksum".to_owned());
                }
                break;
            }
            c if c.is_ascii_alphabetic() => {
                let letter = c.to_ascii_uppercase();
                let letter_at = i;
                i += 1;
                skip_ws(&mut i);
                let start = i;
                while i < b.len() && matches!(b[i], b'0'..=b'9' | b'.' | b'+' | b'-') {
                    i += 1;
                }
                let number = &line[start..i];
                // `NaN` and `inf` would read as words of their own (`N`, `A`, `N`): say what
                // they are instead.
                let name_len = b[i..]
                    .iter()
                    .take_while(|c| c.is_ascii_alphabetic())
                    .count();
                let name = &line[i..i + name_len];
                if matches!(number, "" | "+" | "-")
                    && ["nan", "inf", "infinity"]
                        .iter()
                        .any(|n| name.eq_ignore_ascii_case(n))
                {
                    let written = line[letter_at..i + name_len].to_owned();
                    i += name_len;
                    words.push(Token::Word(Word {
                        letter,
                        value: None,
                        bad: Some(format!(
                            "{written}: NaN and infinity are not numbers: a G-code word needs a \
                             finite number"
                        )),
                    }));
                    continue;
                }
                let shown = || {
                    let mut t: String = number.chars().take(24).collect();
                    if number.len() > 24 {
                        t.push('…');
                    }
                    format!("{}{t}", letter as char)
                };
                // `5e2` right after a number, with no space: G-code has no exponents, so it
                // reads as `X5 E2`, but the program that wrote it (printf's `%g`, Python's
                // `str`) meant 500. Only a lower-case `e` with a whole exponent is taken so:
                // compact G-code (`Y5E4`) writes its words in capitals.
                let tail = b.get(i + 1..).map_or(0, |rest| {
                    let sign = usize::from(matches!(rest.first(), Some(b'+' | b'-')));
                    let digits = rest[sign..]
                        .iter()
                        .take_while(|c| c.is_ascii_digit())
                        .count();
                    if digits > 0 { 1 + sign + digits } else { 0 }
                });
                let exponent = tail > 0
                    && b[i] == b'e'
                    && number.ends_with(|c: char| c.is_ascii_digit() || c == '.');
                let (value, bad) = match number.parse::<f64>() {
                    _ if exponent => (
                        None,
                        Some(format!(
                            "{}{}: a number in exponent notation, which G-code does not have: \
                             it would read as {} then an E word; write the number out, or put \
                             a space before the E word",
                            shown(),
                            &line[i..i + tail],
                            shown()
                        )),
                    ),
                    _ if number.is_empty() => (None, None),
                    Ok(v) if v.is_finite() => (Some(v), None),
                    Ok(_) => (
                        None,
                        Some(format!("the number of {} is too large", shown())),
                    ),
                    Err(_) => (None, Some(format!("malformed number in {}", shown()))),
                };
                words.push(Token::Word(Word { letter, value, bad }));
                if letter == b'M' && value.is_some_and(|v| TEXT_M_CODES.contains(&v)) {
                    break;
                }
            }
            _ => {
                let ch = line.get(i..).and_then(|s| s.chars().next()).unwrap_or('?');
                return Err(format!("unexpected character {ch:?}"));
            }
        }
    }
    Ok(words)
}

/// A command word's name for messages: `G1`, `M862.3`, `T0`.
pub(super) fn command_name(letter: u8, value: f64) -> String {
    format!("{}{value}", letter as char)
}

/// The supported and known commands, by letter and number (tenths: G90.1 is `(b'G', 901)`).
pub(super) fn code(letter: u8, value: f64) -> Option<(u8, u32)> {
    let tenths = value * 10.0;
    ((0.0..1e5).contains(&value) && (tenths - tenths.round()).abs() < 1e-6)
        .then(|| (letter, tenths.round() as u32))
}

/// Known `M` codes that leave the path alone (ignored, named in the warnings without the word
/// "unknown"). Any other `M` code is ignored too, as unknown.
pub(super) fn known_m(n: u32) -> Option<&'static str> {
    Some(match n / 10 {
        _ if n % 10 != 0 && n / 10 != 862 => return None,
        2 | 30 => "program end (M30 also deletes an SD file in Marlin)",
        0 | 1 | 17 | 18 | 84 | 226 | 400 | 600 | 601 | 602 => "pause, stepper or wait",
        104 | 109 | 140 | 190 | 141 | 191 | 105 | 108 | 155 | 303 | 306 => "temperature",
        106 | 107 | 710 => "fan",
        20..=39 | 524 | 928 => "SD card",
        73 | 117 | 118 | 300 | 150 | 990 => "message, progress or signal",
        110 | 111 | 114 | 115 | 119 | 120 | 121 | 503 | 500 | 501 | 502 | 504 => "host or report",
        92 | 201..=205 | 207..=209 | 220 | 221 | 566 | 906 | 907 | 900 | 593 => {
            "motion or extrusion setting"
        }
        420 | 486 | 862 | 569 | 350 | 280 | 355 => "machine setting",
        _ => return None,
    })
}

/// Why a `G` or `M` code that is neither supported nor harmless is an error.
pub(super) fn unsupported(letter: u8, n: u32) -> Option<&'static str> {
    if letter == b'M' {
        return matches!(n, 2060 | 4280)
            .then_some("a home offset shifts the coordinates of every later move");
    }
    Some(match n {
        180 | 190 => "only the XY plane (G17) is supported; a plane change makes arcs leave it",
        50..=59 => "splines are not supported; ask the slicer for lines and arcs",
        530..=599 => "work offsets shift the coordinates of every later move",
        680 => "coordinate rotation changes every later move",
        410 | 420 | 430 => "cutter or tool-length compensation offsets the path",
        60 | 120 | 260 | 270 | 300..=399 | 600 | 610 => "it moves the nozzle by itself",
        730..=790 | 810..=890 => "canned cycles move the nozzle by themselves",
        930 | 950 => "inverse-time or per-revolution feed is not supported",
        _ => "an unknown G code may move the nozzle",
    })
}
