//! `pwm-plan`: the thin binary. Everything lives in the library; see [`pwm_plan::cli`].

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(pwm_plan::cli::main())
}
