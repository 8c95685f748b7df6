//! The `perimo` command line.

use clap::{Parser, Subcommand};
use perimo_adapt::Method;
use perimo_controller::ConfigError;
use perimo_runtime::config::DaemonConfig;
use perimo_runtime::daemon::{RunOptions, run_daemon, summary_text};
use perimo_runtime::exit::{self, REFUSED};
use perimo_runtime::sim_server::{SimServerOptions, run_sim_server};
use perimo_runtime::wipe::Ending;
use perimo_runtime::wipe::{Scenario, run_scenario, summary_table};
use perimo_runtime::{CoachSpec, SurfaceSpec};
use perimo_runtime::{esay, say};
use perimo_sim::RobotModel;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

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
    /// Run a grid of wiping scenarios (robots × surfaces × methods × forces
    /// × seeds) on every core and write one table of their metrics.
    Sweep(SweepArgs),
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
    /// Stop cleanly after this many seconds (default: run until SIGINT,
    /// SIGTERM, SIGHUP or SIGQUIT).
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
    #[arg(long)]
    robot: RobotModel,
    /// The surface: flat, tilted:DEG (|DEG| <= 15), curved:RADIUS_M (0.2-10 m),
    /// step:HEIGHT_M (-0.05 to 0.02 m; the edge under the wiping centre,
    /// along the wipe, the far side higher by HEIGHT_M).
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
    /// Stop cleanly after this many seconds (default: run until SIGINT,
    /// SIGTERM, SIGHUP or SIGQUIT).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
}

/// The options of an arm from its URDF file (`--robot PATH`).
#[derive(clap::Args, Debug)]
struct UrdfArgs {
    /// With a URDF --robot: the link the arm stands on.
    #[arg(long, value_name = "LINK")]
    base_link: Option<String>,
    /// With a URDF --robot: the link the wrist sensor and the sponge are
    /// mounted on (they are added there).
    #[arg(long, value_name = "LINK")]
    flange_link: Option<String>,
    /// With a URDF --robot: the sensor's mounting face in the flange frame,
    /// "x y z roll pitch yaw" (m, rad) [default: at the flange].
    #[arg(long, value_name = "X Y Z R P Y")]
    tool_mount: Option<String>,
    /// With a URDF --robot: a directory where `package://NAME/...` meshes
    /// are looked up (also ROS_PACKAGE_PATH and the URDF's parent
    /// directories); may be repeated.
    #[arg(long, value_name = "DIR")]
    package_dir: Vec<std::path::PathBuf>,
    /// With a URDF --robot: how the arm is driven, torque-impedance (joint
    /// torques with a Cartesian impedance at the tool) or joint-position (a
    /// stiff joint servo; the commands go through IK) [default:
    /// torque-impedance].
    #[arg(long, value_name = "MODE")]
    control: Option<String>,
}

#[derive(clap::Args, Debug)]
struct WipeArgs {
    /// The arm: a preset (kuka-lwr4, armar3, cbi), or the path of a URDF
    /// file (with --base-link and --flange-link).
    #[arg(long, default_value = "kuka-lwr4")]
    robot: String,
    #[command(flatten)]
    urdf: UrdfArgs,
    /// The surface: flat, tilted:DEG (|DEG| <= 15), curved:RADIUS_M (0.2-10 m),
    /// step:HEIGHT_M (-0.05 to 0.02 m; the edge under the wiping centre,
    /// along the wipe, the far side higher by HEIGHT_M).
    #[arg(long, default_value = "tilted:10")]
    surface: SurfaceSpec,
    /// The adaptation law: change-reference, direct, derived
    /// [default: change-reference, or the --config file's].
    #[arg(long)]
    method: Option<Method>,
    /// Desired contact force, N, in [1, 35] (at least the contact threshold) [default: 6, or the --config file's].
    #[arg(long)]
    force: Option<f64>,
    /// A sinusoidal reference force over the period, F_0 (1 + M sin φ)
    /// (the paper's Fig. 7): its relative amplitude M in [0, 1), with
    /// F_0 (1 − M) at least the contact threshold [default: 0, or the
    /// --config file's].
    #[arg(long, value_name = "M")]
    force_modulation: Option<f64>,
    /// Periods of adaptation after contact, 1..=1000.
    #[arg(long, default_value_t = 15)]
    periods: usize,
    /// The coach: none, force (pushes learned from the measured force, eq.
    /// 26), position-error (the same pushes, the arm compliant across the
    /// wipe and the push learned from its displacement, eq. 32; not on the
    /// position-controlled armar3), gesture, markers.
    #[arg(long, default_value = "force")]
    coach: CoachSpec,
    /// Control rate, Hz, in [100, 2000] [default: 500, or the --config file's].
    #[arg(long)]
    rate: Option<f64>,
    /// Seed of the simulated noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory (default runs/<timestamp>/). Refused if another
    /// running process writes into it, or if it holds an earlier run.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the earlier run in --out (its run.mcap, metrics.json, summary.json).
    #[arg(long)]
    overwrite: bool,
    /// Stamp run.mcap with UNIX wall-clock time (log_time, publish_time and
    /// the messages' timestamp, read when each record is made) instead of
    /// the simulated time from 0 (`log.wall_clock` of `perimo run`).
    #[arg(long)]
    wall_clock: bool,
    /// After the coaching, switch the motion back to the original pattern
    /// (the paper's Fig. 10), run 2 more periods and report how far the
    /// motion is from the one before coaching (metrics.json: coaching,
    /// restored_distance_m).
    #[arg(long)]
    restore_after_coaching: bool,
    /// Start from a saved skill instead of a demonstration. It must have
    /// been learned on this arm, in task space, to the end (see
    /// --allow-foreign-skill), and stay in the workspace when replayed.
    #[arg(long)]
    skill: Option<PathBuf>,
    /// Start from --skill even if it was learned on another arm, its file
    /// does not say, or its learning did not finish.
    #[arg(long, requires = "skill")]
    allow_foreign_skill: bool,
    /// Print nothing but the summary.
    #[arg(long)]
    quiet: bool,
    /// Take the controller's settings from FILE (the `[controller]` table of
    /// a `perimo run` configuration, see `perimo config --default`);
    /// --method, --force and --rate override its method, force and rate
    /// when they are given.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
struct SweepArgs {
    /// Take the grid from FILE instead of the flags below: TOML with the
    /// keys of `perimo.sweep`'s dict (robot, surface, method, force, seed:
    /// each a list or one value; periods, coach, rate, base_link,
    /// flange_link, tool_mount, package_dirs), the others at their defaults.
    #[arg(long, value_name = "FILE", conflicts_with_all = [
        "robot", "surface", "method", "force", "seed", "periods", "coach", "rate",
        "base_link", "flange_link", "tool_mount", "package_dir", "config",
    ])]
    grid: Option<PathBuf>,
    /// Take every scenario's controller settings from FILE, as `perimo wipe
    /// --config` does (the `[controller]` table of a `perimo run`
    /// configuration); each scenario's method, force and rate override its
    /// method, force and rate. (A grid file names it as `config`.)
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// The arms, comma-separated: presets (kuka-lwr4, armar3, cbi) or paths
    /// of URDF files (with --base-link and --flange-link, which apply to
    /// every URDF arm of the list).
    #[arg(long, value_delimiter = ',', default_value = "kuka-lwr4")]
    robot: Vec<String>,
    #[command(flatten)]
    urdf: UrdfArgs,
    /// The surfaces, comma-separated, each as `perimo wipe --surface`
    /// names it: flat, tilted:DEG, curved:RADIUS_M, step:HEIGHT_M.
    #[arg(long, value_delimiter = ',', default_value = "tilted:10")]
    surface: Vec<String>,
    /// The adaptation laws, comma-separated: change-reference, direct, derived
    /// [default: the --config file's, or change-reference].
    #[arg(long, value_delimiter = ',')]
    method: Vec<String>,
    /// Desired contact forces, N, comma-separated, each in [1, 35].
    #[arg(long, value_delimiter = ',', default_value = "6")]
    force: Vec<f64>,
    /// Seeds of the simulated noise, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    seed: Vec<u64>,
    /// Periods of adaptation after contact, 1..=1000 (every scenario).
    #[arg(long, default_value_t = 15)]
    periods: usize,
    /// The coach of every scenario: none, force, gesture, markers.
    #[arg(long, default_value = "none")]
    coach: String,
    /// Control rate, Hz, in [100, 2000] (every scenario).
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Scenarios run at once, on as many threads [default: the cores available].
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Output directory of the table, sweep.csv (default
    /// runs/sweep-<timestamp>/). Refused if another running process writes
    /// into it, or if it holds an earlier run or sweep.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the earlier run or sweep in --out.
    #[arg(long)]
    overwrite: bool,
    /// Print nothing but the summary (no line per finished scenario).
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Cmd::Wipe(a) => wipe(a),
        Cmd::Sweep(a) => sweep(a),
        Cmd::Config(a) => config_cmd(a),
        Cmd::Run(a) => run_cmd(a),
        Cmd::SimServer(a) => sim_server_cmd(a),
        Cmd::GestureProbe(a) => gesture_probe(a),
    }
}

/// Prints `error: {e}` and returns the exit code of refused input.
fn refuse(e: impl std::fmt::Display) -> ExitCode {
    esay!("error: {e}");
    ExitCode::from(REFUSED)
}

/// Prints `error: {e}` and returns the exit code the error stands for.
fn fail(e: &perimo_runtime::Error) -> ExitCode {
    esay!("error: {e}");
    ExitCode::from(e.exit_code())
}

fn gesture_probe(a: ProbeArgs) -> ExitCode {
    use perimo_ipc::msg::{GestureMsg, RejectReason, monotonic_now_ns};
    use perimo_ipc::transport::{Transport, TransportConfig};
    use perimo_runtime::stats::LatencyHistogram;
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 3600.0) {
        return refuse("--duration must be in (0, 3600] s");
    }
    let node = format!("perimo-gesture-probe-{}", std::process::id());
    let t = match Transport::new(&node, TransportConfig::with_prefix(a.prefix.clone())) {
        Ok(t) => t,
        Err(e) => {
            esay!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    // Every message counts, however old (the publisher may start first).
    let mut sub = match t.subscriber::<GestureMsg>(u64::MAX / 2) {
        Ok(s) => s,
        Err(e) => {
            esay!("error: {e}");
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
    let reasons: serde_json::Map<String, serde_json::Value> = RejectReason::ALL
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
    say!("{out}");
    ExitCode::SUCCESS
}

/// The arm of `--robot` and the URDF options ([`perimo_runtime::robot_of`]).
fn robot_of(a: &WipeArgs) -> Result<perimo_sim::Robot, String> {
    perimo_runtime::robot_of(&perimo_runtime::RobotArgs {
        robot: &a.robot,
        base_link: a.urdf.base_link.as_deref(),
        flange_link: a.urdf.flange_link.as_deref(),
        tool_mount: a.urdf.tool_mount.as_deref(),
        package_dirs: &a.urdf.package_dir,
        control: a.urdf.control.as_deref(),
    })
}

/// The scenario of `perimo wipe`'s arguments: the `--config` file's
/// controller, then each of --method, --force, --force-modulation and
/// --rate that is given.
fn scenario_of(a: &WipeArgs) -> Result<Scenario, String> {
    // Without a file, the method's own default gains (`ControllerConfig::new`).
    let method = a.method.unwrap_or(Method::ChangeReference);
    let mut sc = Scenario::new(robot_of(a)?, a.surface, method);
    if let Some(p) = &a.config {
        sc.controller = perimo_runtime::config::wipe_controller(p)?;
    }
    // Over a file, the given method with the file's gains.
    if let Some(m) = a.method {
        sc.controller.adaptation.method = m;
    }
    if let Some(f) = a.force {
        sc.controller.force_target_n = f;
    }
    if let Some(m) = a.force_modulation {
        sc.controller.force_modulation = m;
    }
    if let Some(r) = a.rate {
        sc.controller.rate_hz = r;
    }
    sc.periods = a.periods;
    sc.coach = a.coach;
    sc.seed = a.seed;
    sc.progress = !a.quiet;
    if let Some(p) = &a.skill {
        sc.skill = Some(perimo_dmp::Skill::load(p).map_err(|e| e.to_string())?);
    }
    sc.allow_foreign_skill = a.allow_foreign_skill;
    sc.log_wall_clock = a.wall_clock;
    sc.restore_after_coaching = a.restore_after_coaching;
    sc.validate()
        .map_err(|e| flag_error(&e, a.config.is_some()))?;
    Ok(sc)
}

/// A refused value, named as the user gave it: the flag, or the key of the
/// `--config` file.
fn flag_error(e: &ConfigError, from_file: bool) -> String {
    let flag = match e.key.as_str() {
        "rate_hz" => Some("--rate"),
        "force_target_n" => Some("--force"),
        "force_modulation" => Some("--force-modulation"),
        "periods" => Some("--periods"),
        "skill" => Some("--skill"),
        _ => None,
    };
    match (flag, from_file) {
        (Some(f), false) => format!("{f}: {}", e.reason),
        (Some(f), true) => format!("{f} (or controller.{} of --config): {}", e.key, e.reason),
        (None, _) => format!("controller.{}: {}", e.key, e.reason),
    }
}

fn wipe(a: WipeArgs) -> ExitCode {
    let mut sc = match scenario_of(&a) {
        Ok(sc) => sc,
        Err(e) => return refuse(e),
    };
    let out = a.out.unwrap_or_else(|| default_out(""));
    sc.out_dir = Some(out.clone());
    sc.overwrite = a.overwrite;
    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handler(stop.clone());
    exit::stop_when_output_closes(stop.clone());
    match run_scenario(&sc, Some(stop.clone())) {
        Ok(r) => {
            say!("{}", summary_table(&r.metrics, Some(&out)));
            for (e, saved) in &r.write_failures {
                match saved {
                    Some(p) => esay!("error: {e} (written to {} instead)", p.display()),
                    None => esay!("error: {e} (it could not be written anywhere)"),
                }
            }
            ExitCode::from(wipe_exit_code(&r.ending, !r.write_failures.is_empty()))
        }
        Err(e) => fail(&e),
    }
}

/// `runs/{prefix}<UNIX seconds>`: where a run writes without `--out`.
fn default_out(prefix: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    PathBuf::from("runs").join(format!("{prefix}{secs}"))
}

/// `perimo sweep`: the grid checked up front (exit 2, nothing written),
/// the output directory held, the scenarios run on `--jobs` threads, the
/// table written whatever failed. Exit code (README "Sweeps"): 0 when every
/// scenario did all it was asked, 1 when any row is an error, 5 when the
/// table could not be written, 128 + N when a signal stopped it.
fn sweep(a: SweepArgs) -> ExitCode {
    use perimo_runtime::sweep;
    let grid = match &a.grid {
        Some(file) => match sweep::Grid::load(file) {
            Ok(g) => g,
            Err(e) => return refuse(e),
        },
        None => sweep::Grid {
            robot: a.robot,
            surface: a.surface,
            method: a.method,
            force: a.force,
            seed: a.seed,
            periods: a.periods,
            coach: a.coach,
            rate: a.rate,
            base_link: a.urdf.base_link,
            flange_link: a.urdf.flange_link,
            tool_mount: a.urdf.tool_mount,
            package_dirs: a.urdf.package_dir,
            control: a.urdf.control,
            config: a.config,
        },
    };
    let points = match (grid.points(), &a.grid) {
        (Ok(p), _) => p,
        (Err(e), Some(file)) => return refuse(format_args!("{}: {e}", file.display())),
        (Err(e), None) => {
            return refuse(format_args!("--{} {}", e.key.replace('_', "-"), e.reason));
        }
    };
    if a.jobs == Some(0) {
        return refuse("--jobs must be at least 1");
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
    let out = a.out.unwrap_or_else(|| default_out("sweep-"));
    let held = match perimo_runtime::out_dir::OutDir::claim(
        &out,
        a.overwrite,
        "pass --overwrite",
        "perimo sweep",
    ) {
        Ok(h) => h,
        Err(e) => return fail(&e),
    };
    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handler(stop.clone());
    exit::stop_when_output_closes(stop.clone());
    if !a.quiet {
        esay!(
            "perimo sweep: {} scenarios on {} thread(s) into {}",
            points.len(),
            jobs.min(points.len()),
            out.display()
        );
    }
    let total = points.len();
    let quiet = a.quiet;
    let rows = sweep::run_points(&points, jobs, Some(stop.clone()), &|done, row| {
        if !quiet {
            esay!("{}", sweep::progress_line(done, total, row));
        }
    });
    let failed = rows.iter().filter(|r| !sweep::is_ok(r)).count();
    let path = held.path().join(sweep::CSV_FILE);
    let (saved, err) = perimo_runtime::skills::write_with_fallback(&sweep::to_csv(&rows), &path);
    drop(held);
    say!(
        "{} scenarios: {} ok, {failed} failed; table: {}",
        rows.len(),
        rows.len() - failed,
        saved.as_deref().unwrap_or(&path).display()
    );
    if let Some(e) = err {
        match saved {
            Some(p) => esay!("error: {e} (written to {} instead)", p.display()),
            None => esay!("error: {e} (it could not be written anywhere)"),
        }
        return ExitCode::from(exit::IO_FAILED);
    }
    let code = if stop.load(std::sync::atomic::Ordering::Relaxed) {
        wipe_exit_code(&Ending::Stopped, false)
    } else if failed > 0 {
        exit::FAILED
    } else {
        exit::OK
    };
    ExitCode::from(code)
}

/// The exit code of a finished `perimo wipe` (README "Exit codes").
fn wipe_exit_code(ending: &Ending, write_failed: bool) -> u8 {
    match ending {
        _ if write_failed => exit::IO_FAILED,
        Ending::Completed => exit::OK,
        Ending::TimeLimit => exit::ENDED_EARLY,
        Ending::Held(_) => exit::HELD,
        Ending::Stopped if exit::output_closed() => exit::OUTPUT_CLOSED,
        Ending::Stopped => match LAST_SIGNAL.load(std::sync::atomic::Ordering::Relaxed) {
            0 => exit::stopped_by_signal(signal_hook::consts::SIGINT),
            sig => exit::stopped_by_signal(sig as i32),
        },
        Ending::Failed(_) => exit::FAILED,
    }
}

/// Prints `error: {e}` and returns the exit code: that of refused input
/// when the run was refused before it started (the robot or the output
/// directory is another process's), else failure.
/// SIGINT, SIGTERM, SIGHUP (the terminal closed) and SIGQUIT (Ctrl-\) set
/// `stop`: the run then finishes its log, saves the skill and writes its
/// summary, whichever ended it.
fn install_signal_handler(stop: Arc<AtomicBool>) {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM};
    for sig in [SIGINT, SIGTERM, SIGHUP, SIGQUIT] {
        let _ = signal_hook::flag::register(sig, stop.clone());
        // Which one, for the exit code (128 + its number).
        let _ = signal_hook::flag::register_usize(sig, LAST_SIGNAL.clone(), sig as usize);
    }
}

/// The last signal that stopped the run (0: none).
static LAST_SIGNAL: std::sync::LazyLock<Arc<std::sync::atomic::AtomicUsize>> =
    std::sync::LazyLock::new(|| Arc::new(std::sync::atomic::AtomicUsize::new(0)));

fn config_cmd(a: ConfigArgs) -> ExitCode {
    if a.default {
        exit::out(format_args!("{}", perimo_runtime::config::default_toml()));
        return if exit::output_closed() {
            ExitCode::from(exit::IO_FAILED)
        } else {
            ExitCode::SUCCESS
        };
    }
    let Some(path) = a.check else {
        return ExitCode::from(REFUSED);
    };
    match DaemonConfig::load(&path) {
        Ok(_) => {
            say!("ok");
            ExitCode::SUCCESS
        }
        Err(e) => refuse(format_args!("{}: {e}", path.display())),
    }
}

fn duration_arg(d: Option<f64>) -> Result<Option<std::time::Duration>, ExitCode> {
    match d {
        None => Ok(None),
        Some(s) if s.is_finite() && s > 0.0 && s < 1e9 => {
            Ok(Some(std::time::Duration::from_secs_f64(s)))
        }
        Some(s) => Err(refuse(format_args!(
            "--duration must be a positive number of seconds, got {s}"
        ))),
    }
}

fn run_cmd(a: RunArgs) -> ExitCode {
    let cfg = match DaemonConfig::load(&a.config) {
        Ok(c) => c,
        Err(e) => return refuse(format_args!("{}: {e}", a.config.display())),
    };
    let duration = match duration_arg(a.duration) {
        Ok(d) => d,
        Err(code) => return code,
    };
    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handler(stop.clone());
    exit::stop_when_output_closes(stop.clone());
    let opts = RunOptions {
        duration,
        stop: stop.clone(),
        progress: !a.quiet,
        free_run: a.free_run,
    };
    match run_daemon(&cfg, &opts) {
        Ok(s) => {
            say!("{}", summary_text(&s));
            // A daemon runs until it is stopped: a signal or --duration is
            // its normal end.
            let code = if !s.write_failures.is_empty() {
                exit::IO_FAILED
            } else if s.final_phase == perimo_controller::Phase::Hold.name() {
                exit::HELD
            } else if exit::output_closed() {
                exit::OUTPUT_CLOSED
            } else {
                exit::OK
            };
            ExitCode::from(code)
        }
        Err(e) => fail(&e),
    }
}

fn sim_server_cmd(a: SimServerArgs) -> ExitCode {
    let duration = match duration_arg(a.duration) {
        Ok(d) => d,
        Err(code) => return code,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let opts = SimServerOptions {
        robot: a.robot,
        surface: a.surface,
        rate_hz: a.rate,
        prefix: a.prefix,
        seed: a.seed,
        damping_ratio: a.damping_ratio,
        command_max_age_ms: a.command_max_age_ms,
        watchdog_ms: a.watchdog_ms,
        duration,
        stop: stop.clone(),
    };
    if let Err(e) = opts.validate() {
        return refuse(e);
    }
    install_signal_handler(stop.clone());
    exit::stop_when_output_closes(stop);
    esay!(
        "perimo sim-server: {} at {} Hz on {}/robot/{{state,command}}",
        opts.robot,
        opts.rate_hz,
        opts.prefix
    );
    match run_sim_server(&opts) {
        Ok(s) => {
            say!(
                "{}",
                serde_json::to_string(&s).expect("the summary is plain data")
            );
            ExitCode::SUCCESS
        }
        Err(e) => fail(&e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wipe_args(args: &[&str]) -> WipeArgs {
        let mut argv = vec!["perimo", "wipe"];
        argv.extend_from_slice(args);
        match Cli::try_parse_from(argv).unwrap().command {
            Cmd::Wipe(a) => a,
            other => panic!("not wipe: {other:?}"),
        }
    }

    /// The --config defect: the CLI's defaults overwrote the file's force,
    /// rate and method, so a file with 9 N and 1000 Hz ran at 6 N and 500 Hz.
    /// A flag overrides the file only when it is given.
    #[test]
    fn wipe_flags_override_the_config_file_only_when_given() {
        let dir = std::env::temp_dir().join(format!("perimo-cli-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("perimo.toml");
        let text = perimo_runtime::config::default_toml()
            .replace("rate_hz = 500.0", "rate_hz = 1000.0")
            .replace("force_target_n = 6.0", "force_target_n = 9.0")
            .replace("force_modulation = 0.0", "force_modulation = 0.2")
            .replacen("method = \"change-reference\"", "method = \"derived\"", 1);
        std::fs::write(&path, text).unwrap();
        let file = path.to_str().unwrap();

        let sc = scenario_of(&wipe_args(&["--config", file])).unwrap();
        assert_eq!(sc.force_n(), 9.0);
        assert_eq!(sc.controller.force_modulation, 0.2);
        let sc = scenario_of(&wipe_args(&["--config", file, "--force-modulation", "0.3"])).unwrap();
        assert_eq!(sc.controller.force_modulation, 0.3);
        assert_eq!(sc.rate_hz(), 1000.0);
        assert_eq!(sc.method(), Method::Derived);

        let sc = scenario_of(&wipe_args(&[
            "--config", file, "--force", "7", "--rate", "250", "--method", "direct",
        ]))
        .unwrap();
        assert_eq!(sc.force_n(), 7.0);
        assert_eq!(sc.rate_hz(), 250.0);
        assert_eq!(sc.method(), Method::Direct);
        // Over the file the given method keeps the file's gains.
        let file_cfg = DaemonConfig::load(&path).unwrap().controller;
        assert_eq!(sc.controller.adaptation.k_p, file_cfg.adaptation.k_p);

        // Without a file: the defaults, and each method with its own gains.
        let sc = scenario_of(&wipe_args(&["--method", "derived"])).unwrap();
        assert_eq!((sc.force_n(), sc.rate_hz()), (6.0, 500.0));
        let derived = perimo_controller::ControllerConfig::new(Method::Derived, 500.0);
        assert_eq!(sc.controller, derived);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Out-of-range flags are refused before anything runs, naming the flag.
    #[test]
    fn out_of_range_flags_are_refused_naming_the_flag() {
        for (args, flag) in [
            (&["--rate", "50"][..], "--rate"),
            (&["--rate", "3000"][..], "--rate"),
            (&["--force", "0"][..], "--force"),
            (&["--force", "60"][..], "--force"),
            (&["--periods", "0"][..], "--periods"),
            (&["--periods", "1001"][..], "--periods"),
            (&["--force-modulation", "1"][..], "--force-modulation"),
            (&["--force-modulation=-0.1"][..], "--force-modulation"),
            (&["--force-modulation", "NaN"][..], "--force-modulation"),
        ] {
            let e = scenario_of(&wipe_args(args)).unwrap_err();
            assert!(e.starts_with(flag), "{args:?}: {e}");
        }
    }
}
