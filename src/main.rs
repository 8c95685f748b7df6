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
    /// Print the default configuration file, or check one.
    Config(ConfigArgs),
    /// Run the controller daemon (built-in simulator or external robot driver).
    Run(RunArgs),
    /// Run the simulator as a robot driver behind {prefix}/robot/state and {prefix}/robot/command.
    SimServer(SimServerArgs),
    /// Benchmarks: busy-poll {prefix}/coach/gesture and print, as JSON, how
    /// old each gesture was when it arrived (its send to its receipt).
    #[command(hide = true)]
    GestureProbe(ProbeArgs),
}

#[derive(clap::Args, Debug)]
struct ProbeArgs {
    /// Service prefix (as `transport.prefix` of the daemon).
    #[arg(long, default_value = "perimo")]
    prefix: String,
    /// Stop after this many seconds.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
}

#[derive(clap::Args, Debug)]
#[command(group = clap::ArgGroup::new("what").required(true).args(["default", "check"]))]
struct ConfigArgs {
    /// Print the default configuration, every key commented.
    #[arg(long)]
    default: bool,
    /// Parse and validate FILE: prints "ok", or the error and exits with 2.
    #[arg(long, value_name = "FILE")]
    check: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
struct RunArgs {
    /// The configuration file (see `perimo config --default`).
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// Stop cleanly after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Print only the summary, no phase transitions.
    #[arg(long)]
    quiet: bool,
    /// Soak tests: run the loop as fast as possible (no sleeping);
    /// `--duration` then counts controller time.
    #[arg(long, hide = true)]
    free_run: bool,
}

#[derive(clap::Args, Debug)]
struct SimServerArgs {
    /// The arm: kuka-lwr4, armar3, cbi.
    #[arg(long, value_parser = parse_robot)]
    robot: perimo_sim::RobotModel,
    /// The surface: flat, tilted:DEG, curved:RADIUS_M, step:HEIGHT_M.
    #[arg(long, default_value = "tilted:10")]
    surface: SurfaceSpec,
    /// Simulation steps per second, Hz.
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Service prefix (as `transport.prefix` of the daemon).
    #[arg(long, default_value = "perimo")]
    prefix: String,
    /// Seed of the simulated sensor noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Damping ratio of the Cartesian impedance law (the command carries only stiffness).
    #[arg(long, default_value_t = 0.9)]
    damping_ratio: f64,
    /// Commands older than this are ignored, ms.
    #[arg(long, default_value_t = 100.0)]
    command_max_age_ms: f64,
    /// Watchdog: without a valid command for this long (after the first),
    /// the arm stops (torque-controlled arms 1 cm up from the tool's pose,
    /// position-controlled ones at their joint angles), ms.
    #[arg(long, default_value_t = 200.0)]
    watchdog_ms: f64,
    /// Stop cleanly after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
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
    /// Take the controller's settings from FILE (the `[controller]` table of
    /// a `perimo run` configuration, see `perimo config --default`);
    /// --method, --force and --rate override its method, force and rate.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Cmd::Wipe(a) => wipe(a),
        Cmd::Config(a) => config_cmd(a),
        Cmd::Run(a) => run_cmd(a),
        Cmd::SimServer(a) => sim_server_cmd(a),
        Cmd::GestureProbe(a) => gesture_probe(a),
    }
}

fn gesture_probe(a: ProbeArgs) -> ExitCode {
    use perimo::msg::{GestureMsg, monotonic_now_ns};
    use perimo::stats::LatencyHistogram;
    use perimo::transport::{Transport, TransportConfig};
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 3600.0) {
        eprintln!("error: --duration must be in (0, 3600] s");
        return ExitCode::from(2);
    }
    let node = format!("perimo-gesture-probe-{}", std::process::id());
    let t = match Transport::new(&node, TransportConfig::with_prefix(a.prefix.clone())) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    // Every message counts, however old (the publisher may start first).
    let mut sub = match t.subscriber::<GestureMsg>(u64::MAX / 2) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut hist = LatencyHistogram::default();
    let end = monotonic_now_ns() + (a.duration * 1e9) as u64;
    loop {
        let now = monotonic_now_ns();
        if now >= end {
            break;
        }
        if let Some(m) = sub.latest(now) {
            hist.record(monotonic_now_ns().saturating_sub(m.timestamp_ns));
        } else {
            std::hint::spin_loop();
        }
    }
    let c = sub.counters();
    let reasons: serde_json::Map<String, serde_json::Value> = perimo::msg::RejectReason::ALL
        .iter()
        .filter(|r| c.by_reason[r.index()] > 0)
        .map(|r| (format!("{r:?}"), c.by_reason[r.index()].into()))
        .collect();
    let out = serde_json::json!({
        "received": c.received,
        "superseded": c.superseded,
        "rejected": reasons,
        "latency_us": hist.summary(),
    });
    println!("{out}");
    ExitCode::SUCCESS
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
    if let Some(p) = &a.config {
        match perimo::config::DaemonConfig::load(p) {
            Ok(c) if c.controller.space != perimo::controller::MotionSpace::Task => {
                eprintln!(
                    "error: {}: controller.space = \"joint\": `perimo wipe` runs the task-space \
                     wiping pipeline; a joint-space controller runs with `perimo run`",
                    p.display()
                );
                return ExitCode::from(2);
            }
            Ok(c) => sc.controller = c.controller,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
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

fn config_cmd(a: ConfigArgs) -> ExitCode {
    if a.default {
        print!("{}", perimo::config::default_toml());
        return ExitCode::SUCCESS;
    }
    let Some(path) = a.check else {
        return ExitCode::from(2);
    };
    match perimo::config::DaemonConfig::load(&path) {
        Ok(_) => {
            println!("ok");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {}: {e}", path.display());
            ExitCode::from(2)
        }
    }
}

fn duration_arg(d: Option<f64>) -> Result<Option<std::time::Duration>, ExitCode> {
    match d {
        None => Ok(None),
        Some(s) if s.is_finite() && s > 0.0 && s < 1e9 => {
            Ok(Some(std::time::Duration::from_secs_f64(s)))
        }
        Some(s) => {
            eprintln!("error: --duration must be a positive number of seconds, got {s}");
            Err(ExitCode::from(2))
        }
    }
}

fn run_cmd(a: RunArgs) -> ExitCode {
    let cfg = match perimo::config::DaemonConfig::load(&a.config) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {}: {e}", a.config.display());
            return ExitCode::from(2);
        }
    };
    let duration = match duration_arg(a.duration) {
        Ok(d) => d,
        Err(code) => return code,
    };
    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handler(stop.clone());
    let opts = perimo::daemon::RunOptions {
        duration,
        stop: stop.clone(),
        progress: !a.quiet,
        free_run: a.free_run,
    };
    match perimo::daemon::run_daemon(&cfg, &opts) {
        Ok(s) => {
            println!("{}", perimo::daemon::summary_text(&s));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn sim_server_cmd(a: SimServerArgs) -> ExitCode {
    if !(a.rate.is_finite() && (50.0..=2000.0).contains(&a.rate)) {
        eprintln!("error: --rate must be in [50, 2000] Hz, got {}", a.rate);
        return ExitCode::from(2);
    }
    if !(a.damping_ratio.is_finite() && a.damping_ratio > 0.0 && a.damping_ratio <= 10.0) {
        eprintln!(
            "error: --damping-ratio must be in (0, 10], got {}",
            a.damping_ratio
        );
        return ExitCode::from(2);
    }
    if !(a.command_max_age_ms.is_finite() && (1.0..=10_000.0).contains(&a.command_max_age_ms)) {
        eprintln!(
            "error: --command-max-age-ms must be in [1, 10000], got {}",
            a.command_max_age_ms
        );
        return ExitCode::from(2);
    }
    if !(a.watchdog_ms.is_finite() && (1.0..=10_000.0).contains(&a.watchdog_ms)) {
        eprintln!(
            "error: --watchdog-ms must be in [1, 10000], got {}",
            a.watchdog_ms
        );
        return ExitCode::from(2);
    }
    let duration = match duration_arg(a.duration) {
        Ok(d) => d,
        Err(code) => return code,
    };
    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handler(stop.clone());
    let opts = perimo::daemon::SimServerOptions {
        robot: a.robot,
        surface: a.surface,
        rate_hz: a.rate,
        prefix: a.prefix,
        seed: a.seed,
        damping_ratio: a.damping_ratio,
        command_max_age_ms: a.command_max_age_ms,
        watchdog_ms: a.watchdog_ms,
        duration,
        stop,
    };
    eprintln!(
        "perimo sim-server: {} at {} Hz on {}/robot/{{state,command}}",
        perimo::scenario::robot_name(opts.robot),
        opts.rate_hz,
        opts.prefix
    );
    match perimo::daemon::run_sim_server(&opts) {
        Ok(s) => {
            println!(
                "{}",
                serde_json::to_string(&s).expect("the summary is plain data")
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
