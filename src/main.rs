//! The `perimo` command line.

use clap::{Parser, Subcommand};
use perimo::scenario::{
    CoachSpec, Scenario, SurfaceSpec, parse_robot, run_scenario, summary_table,
};
use perimo_adapt::Method;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// perimo: learn a periodic motion from a person, keep a tool in contact with a
/// surface through force feedback, and be coached by pushes and gestures.
#[derive(Parser, Debug)]
#[command(name = "perimo", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Run a whole wiping scenario on the built-in simulator.
    Wipe(WipeArgs),
}

#[derive(clap::Args, Debug)]
struct WipeArgs {
    /// The arm: kuka-lwr4, armar3, cbi.
    #[arg(long, default_value = "kuka-lwr4", value_parser = parse_robot)]
    robot: perimo_sim::RobotModel,
    /// The surface: flat, tilted:DEG, curved:RADIUS_M, step:HEIGHT_M.
    #[arg(long, default_value = "tilted:10")]
    surface: SurfaceSpec,
    /// The adaptation law: change-reference, direct, derived.
    #[arg(long, default_value = "change-reference")]
    method: Method,
    /// Desired contact force, N.
    #[arg(long, default_value_t = 6.0)]
    force: f64,
    /// Periods of adaptation after contact.
    #[arg(long, default_value_t = 15)]
    periods: usize,
    /// The coach: none, force, gesture, markers.
    #[arg(long, default_value = "force")]
    coach: CoachSpec,
    /// Control rate, Hz.
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Seed of the simulated noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory (default runs/<timestamp>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Start from a saved skill instead of a demonstration.
    #[arg(long)]
    skill: Option<PathBuf>,
    /// Print nothing but the summary.
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Cmd::Wipe(a) => wipe(a),
    }
}

fn wipe(a: WipeArgs) -> ExitCode {
    if !(a.force.is_finite() && a.force > 0.0 && a.force <= 50.0) {
        eprintln!("error: --force must be in (0, 50] N, got {}", a.force);
        return ExitCode::from(2);
    }
    if !(a.rate.is_finite() && (100.0..=2000.0).contains(&a.rate)) {
        eprintln!("error: --rate must be in [100, 2000] Hz, got {}", a.rate);
        return ExitCode::from(2);
    }
    if a.periods == 0 || a.periods > 1000 {
        eprintln!("error: --periods must be in 1..=1000, got {}", a.periods);
        return ExitCode::from(2);
    }
    let out = a.out.unwrap_or_else(|| {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        PathBuf::from("runs").join(format!("{secs}"))
    });
    let mut sc = Scenario::new(a.robot, a.surface, a.method);
    sc.force_n = a.force;
    sc.periods = a.periods;
    sc.coach = a.coach;
    sc.rate_hz = a.rate;
    sc.seed = a.seed;
    sc.out_dir = Some(out.clone());
    sc.progress = !a.quiet;
    if let Some(p) = &a.skill {
        match perimo_dmp::Skill::load(p) {
            Ok(s) => sc.skill = Some(s),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handler(stop.clone());
    match run_scenario(&sc, Some(stop.clone())) {
        Ok(r) => {
            println!("{}", summary_table(&r.metrics, Some(&out)));
            if stop.load(Ordering::Relaxed) {
                ExitCode::from(130)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// SIGINT and SIGTERM set `stop`; the scenario then finishes its log and saves the skill.
fn install_signal_handler(stop: Arc<AtomicBool>) {
    let _ = signal_hook::flag::register(signal_hook::consts::SIGINT, stop.clone());
    let _ = signal_hook::flag::register(signal_hook::consts::SIGTERM, stop);
}
