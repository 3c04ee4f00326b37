//! Stable fuzz harness over the input readers: the specimen readers (SVG bytes, G-code text),
//! the robot reader (TOML and URDF text) and the trajectory reader with `verify` behind it.
//!
//! ```text
//! cargo run --example fuzz_readers -- [INPUTS] [SEED]
//! ```
//!
//! Inputs are seeds from the repository mutated by `fuzz/mutate.rs` (deterministic for a
//! seed). Every 100th drawing the specimen reader accepts is also planned (one layer, 10 Hz, no
//! output), so the geometry stages see the odd shapes too. After the INPUTS, INPUTS / 4 more go
//! to the G-code reader from their own generator (so the first four readers see the same inputs
//! as before it was added), then INPUTS / 8 to the floor reader (`--floor`) on mutations of a
//! small grid. Every input runs under `catch_unwind`; the first panic saves the
//! input to `fuzz/crashes/` and exits 1. The regression corpus (`fuzz/regressions/`) is
//! replayed first. cargo-fuzz would need a nightly toolchain; this needs none.

#[path = "mutate.rs"]
mod mutate;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::Instant;

use mutate::{FLOOR, GCODE_SEEDS, GCODE_TOKENS, Rng, SVG_SEEDS, TOML, URDF, input, input_with};
use pwm_plan::floor::parse_floor;
use pwm_plan::io::specimen::{read_gcode, read_svg};
use pwm_plan::io::trajectory::{CsvSink, read_trajectory_from};
use pwm_plan::plan::plan;
use pwm_plan::robot::Robot;
use pwm_plan::types::PlanOptions;
use pwm_plan::types::Sample;

/// A short real trajectory (the circle example, one layer, 10 Hz) as CSV, to mutate.
fn trajectory_seed(robot: &Robot) -> Vec<u8> {
    let drawing = read_svg(SVG_SEEDS[1], "circle.svg").expect("the example reads");
    let mut opts = PlanOptions::defaults(robot, 1);
    opts.rate = 10.0;
    let mut samples: Vec<Sample> = Vec::new();
    plan(&drawing.into(), robot, &opts, &mut samples).expect("the example plans");
    let mut sink = CsvSink::new(Vec::new(), &robot.joint_names, Path::new("seed.csv")).unwrap();
    for s in &samples {
        pwm_plan::types::SampleSink::push(&mut sink, s).unwrap();
    }
    sink.finish().unwrap()
}

/// Saves `data`, the input that made a reader panic, as `fuzz/crashes/NAME`, and exits 1.
fn crashed(name: &str, data: &[u8], what: &str) -> ! {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/crashes");
    let _ = std::fs::create_dir_all(&dir);
    let file = dir.join(name);
    let _ = std::fs::write(&file, data);
    eprintln!("PANIC on {what}, saved to {}", file.display());
    std::process::exit(1);
}

/// `count` inputs from `make` (on a generator seeded `seed ^ salt`) read by `read`; a panic is
/// saved as `{tag}-seed{seed}-input{n}` and ends the run. Returns (accepted, refused).
fn own_reader(
    (tag, what, count): (&str, &str, u64),
    (seed, salt): (u64, u64),
    mut make: impl FnMut(&mut Rng) -> Vec<u8>,
    read: impl Fn(&[u8]) -> bool,
) -> [u64; 2] {
    let mut rng = Rng::new(seed ^ salt);
    let mut counts = [0u64; 2];
    for n in 0..count {
        let data = make(&mut rng);
        match catch_unwind(AssertUnwindSafe(|| read(&data))) {
            Ok(ok) => counts[usize::from(!ok)] += 1,
            Err(_) => crashed(
                &format!("{tag}-seed{seed}-input{n}"),
                &data,
                &format!("{what} input {n}"),
            ),
        }
    }
    counts
}

// Long: the regression corpus, the shared generator's four readers (and a plan of every
// hundredth drawing) and the summary, in the order they run; apart they would pass the same
// counters and seeds about.
fn main() {
    let mut args = std::env::args().skip(1);
    let total: u64 = args.next().map_or(100_000, |a| a.parse().expect("INPUTS"));
    let seed: u64 = args.next().map_or(1, |a| a.parse().expect("SEED"));
    let robot = Robot::builtin().expect("the built-in robot loads");
    let traj_seed = trajectory_seed(&robot);
    let toml_seeds: Vec<&[u8]> = vec![TOML.as_bytes()];
    let urdf_seeds: Vec<&[u8]> = vec![URDF.as_bytes()];
    let traj_seeds: Vec<&[u8]> = vec![&traj_seed];
    let mut rng = Rng::new(seed);
    // Targets: [svg, toml, urdf, trajectory]; counts of (accepted, refused).
    let mut counts = [[0u64; 2]; 4];
    let names = [
        "specimen SVG",
        "robot TOML",
        "robot URDF",
        "trajectory CSV + verify",
    ];
    let start = Instant::now();
    // The regression corpus first: every reader that takes its kind of file.
    for (name, data) in mutate::regressions() {
        let text = String::from_utf8_lossy(&data);
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            match name.rsplit('.').next().unwrap_or("") {
                "svg" | "svgz" => drop(read_svg(&data, &name)),
                "gcode" => drop(read_gcode(&text, &name)),
                "urdf" => drop(Robot::from_strs(TOML, &text, &name)),
                "toml" => drop(Robot::from_strs(&text, URDF, &name)),
                _ => drop(read_trajectory_from(&data[..], Path::new(&name))),
            }
        }));
        if outcome.is_err() {
            eprintln!("PANIC on the regression input fuzz/regressions/{name}");
            std::process::exit(1);
        }
    }
    let mut accepted_svg = 0u64;
    // Plans of accepted drawings: (planned, refused).
    let mut planned = [0u64; 2];
    // Half the inputs go to the specimen reader, the rest are shared by the other three.
    for n in 0..total {
        let target = if n % 2 == 0 {
            0
        } else {
            1 + (n / 2 % 3) as usize
        };
        let data = match target {
            0 => input(&mut rng, SVG_SEEDS),
            1 => input(&mut rng, &toml_seeds),
            2 => input(&mut rng, &urdf_seeds),
            _ => input(&mut rng, &traj_seeds),
        };
        let outcome = catch_unwind(AssertUnwindSafe(|| match target {
            0 => match read_svg(&data, "fuzz.svg") {
                Ok(drawing) => {
                    accepted_svg += 1;
                    if accepted_svg % 100 == 0 {
                        let mut opts = PlanOptions::defaults(&robot, 1);
                        opts.rate = 10.0;
                        planned[usize::from(
                            plan(&drawing.into(), &robot, &opts, &mut ()).is_err(),
                        )] += 1;
                    }
                    true
                }
                Err(_) => false,
            },
            1 => Robot::from_strs(&String::from_utf8_lossy(&data), URDF, "fuzz.toml").is_ok(),
            2 => Robot::from_strs(TOML, &String::from_utf8_lossy(&data), "fuzz").is_ok(),
            _ => match read_trajectory_from(&data[..], Path::new("fuzz.csv")) {
                Ok(t) => {
                    let _ = pwm_plan::verify::verify(&t, &robot, None, None);
                    true
                }
                Err(_) => false,
            },
        }));
        match outcome {
            Ok(ok) => counts[target][usize::from(!ok)] += 1,
            Err(_) => crashed(
                &format!("{target}-seed{seed}-input{n}"),
                &data,
                &format!("input {n} ({})", names[target]),
            ),
        }
        if (n + 1) % 100_000 == 0 {
            eprintln!("{} inputs, {:.0} s", n + 1, start.elapsed().as_secs_f64());
        }
    }
    // The G-code and floor readers, each from its own generator.
    let gcode = own_reader(
        ("gcode", "G-code", total / 4),
        (seed, 0x6c0d_e000),
        |rng| input_with(rng, GCODE_SEEDS, GCODE_TOKENS),
        |data| read_gcode(&String::from_utf8_lossy(data), "fuzz.gcode").is_ok(),
    );
    let floor_seeds: Vec<&[u8]> = vec![FLOOR.as_bytes()];
    let floor = own_reader(
        ("floor", "floor", total / 8),
        (seed, 0xf100_0000),
        |rng| input(rng, &floor_seeds),
        |data| parse_floor(&String::from_utf8_lossy(data), "fuzz.csv").is_ok(),
    );
    println!(
        "{} inputs (seed {seed}) in {:.1} s, no panic",
        total + total / 4 + total / 8,
        start.elapsed().as_secs_f64()
    );
    for (name, [ok, refused]) in names.iter().zip(counts) {
        println!("  {name:<24} {ok:>9} accepted {refused:>9} refused");
    }
    println!(
        "  {:<24} {:>9} planned  {:>9} infeasible or refused",
        "plan (every 100th drawing)", planned[0], planned[1]
    );
    println!(
        "  {:<24} {:>9} accepted {:>9} refused",
        "specimen G-code", gcode[0], gcode[1]
    );
    println!(
        "  {:<24} {:>9} accepted {:>9} refused",
        "floor CSV", floor[0], floor[1]
    );
}
