//! A cheap scan of an XML document's nesting depth, run before any parser that recurses.
//!
//! roxmltree (under usvg, and for the URDF checks) parses nested elements by recursion, as do
//! usvg's tree builder and urdf-rs's parser: a document nested some thousands of levels deep
//! overflows the stack and aborts the whole process (in `batch`, every specimen with it).
//! This scan walks the bytes in one loop, with no recursion over elements, and measures how
//! deep elements nest, entity expansions included (an internal entity may hold markup, and a
//! reference to it nests that markup where it stands). It is not a validating parser: it
//! follows tags, comments, CDATA, processing instructions and the DOCTYPE's internal subset
//! well enough to count depth, and leaves every syntax error to the real parser.

use std::collections::HashMap;

/// How deep an XML document nests, and where it first went past a limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TooDeep {
    /// The depth reached (elements, the root element being depth 1), at least the limit + 1.
    pub depth: usize,
    /// 1-based line of the element (or entity reference) that went past the limit.
    pub line: usize,
    /// 1-based column, in characters.
    pub column: usize,
}

/// Entity references nest at most this deep before the scan gives up (roxmltree refuses more
/// than 10 levels of references anyway).
const ENTITY_NESTING: usize = 16;

/// Checks that no element of `text` nests deeper than `limit` levels (the root element is
/// level 1), counting the markup of internal entities where they are referenced.
pub fn check_depth(text: &str, limit: usize) -> Result<(), TooDeep> {
    let entities = entity_values(text);
    let mut memo = HashMap::new();
    match scan(text, limit, &entities, &mut memo, 0) {
        Ok(_) => Ok(()),
        Err((depth, offset)) => {
            let (line, column) = line_column(text, offset);
            Err(TooDeep {
                depth,
                line,
                column,
            })
        }
    }
}

/// 1-based line and column (in characters) of byte `offset` of `text`.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = text.as_bytes()[..offset].iter();
    let line = 1 + before.filter(|&&b| b == b'\n').count();
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let column = 1 + text.get(start..offset).map_or(0, |s| s.chars().count());
    (line, column)
}

/// The deepest nesting of `text` (relative: its top level is 0), or the depth and byte offset
/// where it passed `limit`. `level` counts entity references being expanded.
fn scan(
    text: &str,
    limit: usize,
    entities: &HashMap<&str, &str>,
    memo: &mut HashMap<String, usize>,
    level: usize,
) -> Result<usize, (usize, usize)> {
    let b = text.as_bytes();
    // An entity reference is at most the longest declared name between `&` and `;`.
    let longest = entities.keys().map(|k| k.len()).max();
    let mut depth = 0usize;
    let mut deepest = 0usize;
    let mut i = 0;
    let find =
        |from: usize, pat: &str| text.get(from..).and_then(|s| s.find(pat)).map(|k| from + k);
    while i < b.len() {
        match b[i] {
            b'<' if b[i..].starts_with(b"<!--") => {
                i = find(i + 4, "-->").map_or(b.len(), |k| k + 3);
            }
            b'<' if b[i..].starts_with(b"<![CDATA[") => {
                i = find(i + 9, "]]>").map_or(b.len(), |k| k + 3);
            }
            b'<' if b[i..].starts_with(b"<?") => {
                i = find(i + 2, "?>").map_or(b.len(), |k| k + 2);
            }
            b'<' if b[i..].starts_with(b"<!") => i = skip_declaration(b, i),
            b'<' if b.get(i + 1) == Some(&b'/') => {
                depth = depth.saturating_sub(1);
                i = find(i, ">").map_or(b.len(), |k| k + 1);
            }
            b'<' => {
                let start = i;
                let (end, empty) = tag_end(b, i + 1);
                depth += 1;
                deepest = deepest.max(depth);
                if depth > limit {
                    return Err((depth, start));
                }
                if empty {
                    depth -= 1;
                }
                i = end;
            }
            b'&' if longest.is_some() => {
                let window = &b[i..b.len().min(i + 2 + longest.unwrap_or(0))];
                let end = window.iter().position(|&c| c == b';').map(|k| i + k);
                let name = end.and_then(|e| text.get(i + 1..e)).unwrap_or("");
                if let Some(value) = entities.get(name) {
                    let inner = match memo.get(name) {
                        Some(&d) => d,
                        None if level >= ENTITY_NESTING => return Err((limit + 1, i)),
                        None => {
                            let d = scan(value, limit, entities, memo, level + 1)
                                .map_err(|(d, _)| (d, i))?;
                            memo.insert(name.to_owned(), d);
                            d
                        }
                    };
                    if depth + inner > limit {
                        return Err((depth + inner, i));
                    }
                    deepest = deepest.max(depth + inner);
                }
                i = end.map_or(i + 1, |e| e + 1);
            }
            _ => i += 1,
        }
    }
    Ok(deepest)
}

/// The end (one past `>`) of the tag whose name starts at `i`, and whether it is empty (`/>`);
/// quoted attribute values may hold `>`.
fn tag_end(b: &[u8], mut i: usize) -> (usize, bool) {
    let mut quote = None;
    while i < b.len() {
        match (quote, b[i]) {
            (None, b'"' | b'\'') => quote = Some(b[i]),
            (Some(q), c) if c == q => quote = None,
            (None, b'>') => return (i + 1, i > 0 && b[i - 1] == b'/'),
            _ => {}
        }
        i += 1;
    }
    (b.len(), false)
}

/// The end of a `<!...>` declaration starting at `i` (a DOCTYPE with its internal subset in
/// brackets, whose declarations may quote `>` and hold comments).
fn skip_declaration(b: &[u8], mut i: usize) -> usize {
    let mut quote = None;
    let mut brackets = 0usize;
    i += 2;
    while i < b.len() {
        let c = b[i];
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if b[i..].starts_with(b"<!--") => {
                i = find_bytes(b, i + 4, b"-->").map_or(b.len(), |k| k + 2);
            }
            None => match c {
                b'"' | b'\'' => quote = Some(c),
                b'[' => brackets += 1,
                b']' => brackets = brackets.saturating_sub(1),
                b'>' if brackets == 0 => return i + 1,
                _ => {}
            },
        }
        i += 1;
    }
    b.len()
}

fn find_bytes(b: &[u8], from: usize, pat: &[u8]) -> Option<usize> {
    b.get(from..)?
        .windows(pat.len())
        .position(|w| w == pat)
        .map(|k| from + k)
}

/// The general internal entities the DOCTYPE declares, by name (`<!ENTITY name "value">`);
/// parameter entities (`%`) and external ones hold no markup that lands in the content.
fn entity_values(text: &str) -> HashMap<&str, &str> {
    let mut out = HashMap::new();
    let Some(doctype) = text.find("<!DOCTYPE") else {
        return out;
    };
    let end = skip_declaration(text.as_bytes(), doctype);
    let mut rest = &text[doctype..end.min(text.len())];
    while let Some(k) = rest.find("<!ENTITY") {
        rest = &rest[k + 8..];
        let mut words = rest.trim_start();
        if words.starts_with('%') {
            continue;
        }
        let name_len = words
            .find(|c: char| c.is_whitespace() || c == '"' || c == '\'')
            .unwrap_or(words.len());
        let name = &words[..name_len];
        words = words[name_len..].trim_start();
        let Some(q) = words.chars().next().filter(|c| *c == '"' || *c == '\'') else {
            continue;
        };
        if let Some(close) = words[1..].find(q) {
            out.entry(name).or_insert(&words[1..1 + close]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nested(n: usize) -> String {
        format!("<svg>{}<path/>{}</svg>", "<g>".repeat(n), "</g>".repeat(n))
    }

    #[test]
    fn depth_counts_elements_and_stops_at_the_limit() {
        // svg, n groups, path.
        assert!(check_depth(&nested(8), 10).is_ok());
        let e = check_depth(&nested(9), 10).unwrap_err();
        assert_eq!((e.depth, e.line), (11, 1));
        assert_eq!(e.column, 1 + "<svg>".len() + 9 * 3);
    }

    #[test]
    fn a_very_deep_document_is_refused_without_recursion() {
        let e = check_depth(&nested(1_000_000), 256).unwrap_err();
        assert_eq!(e.depth, 257);
    }

    #[test]
    fn comments_cdata_quotes_and_empty_tags_do_not_nest() {
        let text = "<?xml version=\"1.0\"?>\n<!-- <g><g><g> -->\n<svg a=\"<g>\" b='>'>\
                    <![CDATA[<g><g>]]><g/><g/><g><path d=\"M0 0\"/></g></svg>";
        assert!(check_depth(text, 3).is_ok());
        let e = check_depth(text, 2).unwrap_err();
        assert_eq!((e.depth, e.line), (3, 3));
    }

    #[test]
    fn entity_markup_counts_where_it_is_referenced() {
        let text = "<!DOCTYPE svg [\n<!-- ] > -->\n<!ENTITY a \"<g><g></g></g>\">\n\
                    <!ENTITY b '<g>&a;</g>'>\n<!ENTITY % p \"x\">\n]>\n<svg><g>&b;</g></svg>";
        // svg, g, then b's g and a's two.
        assert!(check_depth(text, 5).is_ok());
        let e = check_depth(text, 4).unwrap_err();
        assert_eq!((e.depth, e.line), (5, 7));
    }

    #[test]
    fn entities_that_refer_to_themselves_end() {
        let text = "<!DOCTYPE x [<!ENTITY a \"<g>&a;</g>\">]><x>&a;</x>";
        assert!(check_depth(text, 1000).is_err());
    }

    #[test]
    fn line_and_column_count_characters() {
        assert_eq!(line_column("ab\néé<g>", 7), (2, 3));
        assert_eq!(line_column("", 0), (1, 1));
    }
}
