use super::lex::{code, command_name};
use super::*;
use crate::io::specimen::mm;

fn words(line: &str) -> Vec<(char, Option<f64>)> {
    tokenize(line)
        .unwrap()
        .into_iter()
        .map(|t| match t {
            Token::Word(w) => (w.letter as char, w.value),
            Token::Macro(m) => (m.chars().next().unwrap_or('?'), None),
        })
        .collect()
}

/// The reason the one bad word of `line` gives.
fn bad(line: &str) -> String {
    let tokens = tokenize(line).unwrap();
    let mut bad = tokens.iter().filter_map(|t| match t {
        Token::Word(w) => w.bad.clone(),
        Token::Macro(_) => None,
    });
    bad.next().unwrap_or_default()
}

#[test]
fn a_number_in_exponent_notation_is_refused_not_split() {
    for (line, written) in [
        ("G1 X5e2 Y100", "X5e2"),
        ("G1 Z1e-05", "Z1e-05"),
        ("G1 X.100e0", "X.100e0"),
        ("G1 X1 E2.5e+1", "E2.5e+1"),
    ] {
        let why = bad(line);
        assert!(
            why.starts_with(&format!("{written}: a number in exponent notation")),
            "{line}: {why}"
        );
    }
    // Capitals, a space or no digits after the `e`: G-code's own words.
    for line in ["G1X10Y5E4", "G1 X5 e2", "G1 X5e", "G1 X5 E.4"] {
        assert_eq!(bad(line), "", "{line}");
    }
    assert_eq!(words("G1X10Y5E4"), words("G1 X10 Y5 E4"));
}

#[test]
fn words_comments_checksums_and_case() {
    assert_eq!(
        words("N12 g1 x-1.5 Y.25 e+2 (a comment) *71 ; rest"),
        vec![
            ('N', Some(12.0)),
            ('G', Some(1.0)),
            ('X', Some(-1.5)),
            ('Y', Some(0.25)),
            ('E', Some(2.0))
        ]
    );
    assert_eq!(words("G1X10Y5E.4"), words("G1 X10 Y5 E0.4"));
    assert_eq!(words("M117 Printing; X1"), vec![('M', Some(117.0))]);
    assert_eq!(
        words("M862.3 P \"MK3S\""),
        vec![('M', Some(862.3)), ('P', None)]
    );
    assert!(words("   ; only a comment").is_empty());
    assert!(words("%").is_empty());
}

#[test]
fn malformed_words_are_refused() {
    assert_eq!(bad("G1 X1.2.3"), "malformed number in X1.2.3");
    assert_eq!(bad("G1 X-"), "malformed number in X-");
    assert_eq!(bad("M115 U3.13.0"), "malformed number in U3.13.0");
    let huge = format!("G1 X1{}", "0".repeat(400));
    assert_eq!(
        bad(&huge),
        format!("the number of X1{}… is too large", "0".repeat(23))
    );
    for (line, needle) in [
        ("G1 X1 (open", "not closed"),
        ("G1 X1 *", "checksum"),
        ("G1 X1 *12 Y", "after the checksum"),
        ("G1 X1 # 2", "unexpected character '#'"),
        ("G1 X1 é", "unexpected character 'é'"),
    ] {
        let e = tokenize(line).unwrap_err();
        assert!(e.contains(needle), "{line}: {e}");
    }
}

#[test]
fn millimetres_in_messages() {
    assert_eq!(mm(0.015), "15");
    assert_eq!(mm(0.0102), "10.2");
    assert_eq!(mm(-1e-9), "0");
    assert_eq!(Unit::Mm.to_m(6000.0) / 60.0, 0.1);
}

#[test]
fn codes_in_tenths() {
    assert_eq!(code(b'G', 1.0), Some((b'G', 10)));
    assert_eq!(code(b'G', 90.1), Some((b'G', 901)));
    assert_eq!(code(b'G', 1.25), None);
    assert_eq!(code(b'G', -1.0), None);
    assert_eq!(command_name(b'M', 862.3), "M862.3");
    assert_eq!(command_name(b'G', 1.0), "G1");
}
