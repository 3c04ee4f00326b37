//! A fast deterministic mutator for the stable fuzz harness (`fuzz/readers.rs`) and the short
//! run in the test suite: no nightly, no dependency, the same inputs for the same seed.
#![allow(dead_code)]

/// xorshift64*: fast and good enough to pick mutations.
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed (any value; 0 is remapped).
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// The next 64 random bits.
    pub fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in `0..n` (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// A token list that starts with the number edges the number mutation picks from (the first
/// 15: the edges of f64, signed zero, integer overflow, a tiny fraction).
macro_rules! with_numbers {
    ($($t:expr),* $(,)?) => {
        [
            "NaN", "nan", "inf", "-inf", "1e308", "-1e308", "1e-308", "0", "-0", "-1", "1e30",
            "1e-30", "4294967296", "18446744073709551616", "0.0000001", $($t),*
        ]
    };
}

/// Tokens that reach the readers' edge cases: numbers at the edges of f64, units, XML syntax,
/// SVG shapes and transforms, TOML and URDF syntax.
pub const TOKENS: &[&str] = &with_numbers![
    "999999999",
    "mm",
    "cm",
    "in",
    "pt",
    "pc",
    "px",
    "%",
    "em",
    "furlong",
    "<",
    ">",
    "/>",
    "</",
    "<!--",
    "-->",
    "<![CDATA[",
    "]]>",
    "&amp;",
    "&#0;",
    "&#x10FFFF;",
    "\"",
    "'",
    "=",
    " ",
    "\n",
    "\0",
    "\u{FEFF}",
    "é",
    "<svg>",
    "</svg>",
    "<g>",
    "</g>",
    "<defs>",
    "<use href=\"#wall\"/>",
    " transform=\"scale(1e30)\"",
    " transform=\"rotate(90)\"",
    " transform=\"matrix(0 0 0 0 0 0)\"",
    " viewBox=\"0 0 0 0\"",
    " width=\"0\"",
    " height=\"-1\"",
    "<rect width=\"1\" height=\"1\"/>",
    "<path d=\"M0 0 L1e9 1e9 Z\"/>",
    "<circle r=\"1e-9\"/>",
    "<polygon points=\"0,0 1,1\"/>",
    "<text>x</text>",
    " d=\"M 0 0 A 1 1 0 0 1 NaN 1\"",
    "M",
    "L",
    "C",
    "Q",
    "A",
    "Z",
    "z",
    "H",
    "V",
    ",",
    "[",
    "]",
    "{",
    "}",
    "[base]",
    "[arm]",
    "[process]",
    "[planning]",
    "max_velocity = [0, 0, 0]",
    "layer_height = -1",
    "rate = 1e308",
    "urdf = \"\"",
    "ik_class = { shoulder = \"front\", elbow = \"down\", wrist = \"flip\" }",
    "<joint",
    "<link name=\"nozzle_tip\"/>",
    "type=\"fixed\"",
    "type=\"continuous\"",
    "type=\"prismatic\"",
    "<limit lower=\"1\" upper=\"-1\" effort=\"1\" velocity=\"0\"/>",
    "<axis xyz=\"0 0 0\"/>",
    "<origin xyz=\"NaN 0 0\" rpy=\"0 0 0\"/>",
    "xyz=\"1e308 1e308 1e308\"",
];

/// Tokens for the G-code reader: the number edges of [`TOKENS`] first (the number mutation
/// picks among the first 15), then G-code words, modes and comment syntax. Kept apart from
/// [`TOKENS`] so that the other readers' inputs stay those of the recorded runs.
pub const GCODE_TOKENS: &[&str] = &with_numbers![
    "\n",
    " ",
    ";",
    "(",
    ")",
    "*",
    "*12",
    "N",
    "N7 ",
    "\"",
    "%",
    "é",
    "\0",
    "G0 ",
    "G1 ",
    "G2 ",
    "G3 ",
    "G4 ",
    "G17\n",
    "G18\n",
    "G20\n",
    "G21\n",
    "G28\n",
    "G28 X\n",
    "G29\n",
    "G80\n",
    "G90\n",
    "G91\n",
    "G90.1\n",
    "G92 E0\n",
    "G92 X0\n",
    "M3\n",
    "M5\n",
    "M82\n",
    "M83\n",
    "M101\n",
    "M103\n",
    "M117 hi;\n",
    "T0\n",
    "START_PRINT\n",
    "X",
    "Y",
    "Z",
    "E",
    "F",
    "I",
    "J",
    "R",
    "P",
    "K",
    "A",
    "S",
    "X0 ",
    "Y0 ",
    "Z0 ",
    "Z10 ",
    "E-1 ",
    "E1 ",
    "F0 ",
    "F6000 ",
    "I-50 ",
    "J50 ",
    "R-50 ",
    "R0 ",
    "X1e4",
    "X99999999",
    "1.2.3",
    "--1",
    "+",
    ".",
    "G1 X0 Y0 E0\n",
    "G2 X0 Y0 I1 J0 E1\n",
    "G3 X1 Y1 R1 E1\n",
];

/// One random mutation of `data`, in place; `seeds` are other inputs to splice from.
pub fn mutate(rng: &mut Rng, data: &mut Vec<u8>, seeds: &[&[u8]]) {
    mutate_with(rng, data, seeds, TOKENS);
}

/// [`mutate`] with another token list (at least 15 tokens, numbers first).
pub fn mutate_with(rng: &mut Rng, data: &mut Vec<u8>, seeds: &[&[u8]], tokens: &[&str]) {
    let len = data.len();
    match rng.below(10) {
        // Flip a bit.
        0 if len > 0 => {
            let i = rng.below(len);
            data[i] ^= 1 << rng.below(8);
        }
        // Set a random byte.
        1 if len > 0 => {
            let i = rng.below(len);
            data[i] = rng.next() as u8;
        }
        // Delete a range.
        2 if len > 0 => {
            let i = rng.below(len);
            let n = 1 + rng.below((len - i).min(64));
            data.drain(i..i + n);
        }
        // Duplicate a range.
        3 if len > 0 => {
            let i = rng.below(len);
            let n = 1 + rng.below((len - i).min(64));
            let chunk = data[i..i + n].to_vec();
            let at = rng.below(data.len() + 1);
            data.splice(at..at, chunk);
        }
        // Truncate.
        4 if len > 0 => data.truncate(rng.below(len)),
        // Splice a piece of another seed.
        5 if !seeds.is_empty() => {
            let other = seeds[rng.below(seeds.len())];
            if !other.is_empty() {
                let i = rng.below(other.len());
                let n = 1 + rng.below((other.len() - i).min(256));
                let at = rng.below(data.len() + 1);
                data.splice(at..at, other[i..i + n].iter().copied());
            }
        }
        // Replace a number with an edge value.
        6 => {
            let digits: Vec<usize> = (0..len).filter(|&i| data[i].is_ascii_digit()).collect();
            if !digits.is_empty() {
                let i = digits[rng.below(digits.len())];
                let mut j = i;
                while j < data.len() && (data[j].is_ascii_digit() || data[j] == b'.') {
                    j += 1;
                }
                let t = tokens[rng.below(15)];
                data.splice(i..j, t.bytes());
            }
        }
        // Insert random bytes.
        7 => {
            let n = 1 + rng.below(16);
            let at = rng.below(len + 1);
            let bytes: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            data.splice(at..at, bytes);
        }
        // Insert a token.
        _ => {
            let t = tokens[rng.below(tokens.len())];
            let at = rng.below(len + 1);
            data.splice(at..at, t.bytes());
        }
    }
}

/// A new input: a seed with one mutation, or (one time in four) 2–8 stacked.
pub fn input(rng: &mut Rng, seeds: &[&[u8]]) -> Vec<u8> {
    input_with(rng, seeds, TOKENS)
}

/// [`input`] with another token list, as [`mutate_with`].
pub fn input_with(rng: &mut Rng, seeds: &[&[u8]], tokens: &[&str]) -> Vec<u8> {
    let mut data = seeds[rng.below(seeds.len())].to_vec();
    // Mostly one mutation, so many inputs stay valid enough to reach deep; sometimes a stack.
    let n = if rng.below(4) == 0 {
        2 + rng.below(7)
    } else {
        1
    };
    for _ in 0..n {
        mutate_with(rng, &mut data, seeds, tokens);
    }
    data
}

/// SVG seeds: the examples and the reader's test files.
pub const SVG_SEEDS: &[&[u8]] = &[
    include_bytes!("../examples/paper-specimen.svg"),
    include_bytes!("../examples/circle.svg"),
    include_bytes!("../examples/concave.svg"),
    include_bytes!("../examples/open-wall.svg"),
    include_bytes!("../examples/notch.svg"),
    include_bytes!("../tests/data/svg/curves.svg"),
    include_bytes!("../tests/data/svg/defs-use.svg"),
    include_bytes!("../tests/data/svg/nested-transform.svg"),
    include_bytes!("../tests/data/svg/units-cm-viewbox.svg"),
    include_bytes!("../tests/data/svg/units-in.svg"),
    include_bytes!("../tests/data/svg/viewbox-offset.svg"),
    include_bytes!("../tests/data/svg/text-only.svg"),
    include_bytes!("../tests/data/svg/zero-rect.svg"),
    include_bytes!("../tests/data/svg/paper-specimen.svgz"),
];

/// G-code seeds: the example and the reader's test files.
pub const GCODE_SEEDS: &[&[u8]] = &[
    include_bytes!("../examples/small-specimen.gcode"),
    include_bytes!("../tests/data/gcode/prusa-square.gcode"),
    include_bytes!("../tests/data/gcode/cura-arcs.gcode"),
    include_bytes!("../tests/data/gcode/relative-g91.gcode"),
    include_bytes!("../tests/data/gcode/inches.gcode"),
    include_bytes!("../tests/data/gcode/pump-m3.gcode"),
];

/// A floor file (`--floor`) to mutate: a 4 × 3 grid with one bump.
pub const FLOOR: &str = "x,y,z\n-1,0,0\n-0.5,0,0\n0,0,0\n0.5,0,0\n-1,0.25,0\n-0.5,0.25,0.012\n\
                         0,0.25,0\n0.5,0.25,0\n-1,0.5,0\n-0.5,0.5,0\n0,0.5,0\n0.5,0.5,0\n";

/// The built-in robot files.
pub const TOML: &str = include_str!("../robots/ridgeback_vs087.toml");
/// The built-in URDF.
pub const URDF: &str = include_str!("../robots/ridgeback_vs087.urdf");

/// The regression corpus, `fuzz/regressions/`: inputs that once crashed, hung or misread a
/// reader, each with the reader it goes to by its extension (`svg`, `gcode`, `urdf`, `toml`,
/// `csv`). The harness replays them before it mutates; `tests/bad_input.rs` on every run.
pub fn regressions() -> Vec<(String, Vec<u8>)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions");
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .map(|d| {
            d.filter_map(Result::ok)
                .filter(|e| e.path().is_file())
                .map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    (name, std::fs::read(e.path()).unwrap_or_default())
                })
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}
