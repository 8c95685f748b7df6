//! The paper's §5.2–5.4 experiments on the built-in simulator, end to end:
//! demonstration → learning → seeking contact → adaptation → coaching, with
//! the thresholds of the controller issue.

use perimo_adapt::Method;
use perimo_runtime::wipe::{RunResult, Scenario, run_scenario};
use perimo_runtime::{CoachSpec, SurfaceSpec};
use perimo_sim::RobotModel;

fn run(robot: RobotModel, surface: SurfaceSpec, method: Method, coach: CoachSpec) -> RunResult {
    let mut sc = Scenario::new(robot, surface, method);
    sc.coach = coach;
    run_scenario(&sc, None).unwrap()
}

/// The force thresholds: within 15 periods of adaptation, over a period,
/// mean |F − F_0| ≤ `mean`, RMS ≤ `rms`, contact ≥ 99 %, peak at first
/// contact ≤ 3 F_0, and the feed-forward alone RMS ≤ 1.5 N.
fn check_force(r: &RunResult, mean: f64, rms: f64) {
    let m = &r.metrics;
    let f = &m.final_;
    let tag = format!("{} {} {}", m.robot, m.surface, m.method);
    assert!(m.aborted.is_none(), "{tag}: {:?}", m.aborted);
    assert!(
        m.periods.len() >= 15,
        "{tag}: only {} periods",
        m.periods.len()
    );
    assert!(
        f.force_mean_error_n <= mean,
        "{tag}: mean |F-F0| {:.3} N",
        f.force_mean_error_n
    );
    assert!(
        f.force_rms_error_n <= rms,
        "{tag}: RMS {:.3} N",
        f.force_rms_error_n
    );
    assert!(
        f.contact_fraction >= 0.99,
        "{tag}: contact {:.3}",
        f.contact_fraction
    );
    assert!(
        f.first_contact_peak_force_n <= 3.0 * m.force_target_n,
        "{tag}: first-contact peak {:.2} N",
        f.first_contact_peak_force_n
    );
    assert!(
        f.feedforward_only_force_rms_error_n <= 1.5,
        "{tag}: feed-forward alone RMS {:.3} N",
        f.feedforward_only_force_rms_error_n
    );
    // The frequency was learned from the demonstration (0.8 Hz, ±3 % drift).
    assert!(
        (m.learned_frequency_hz - m.demo_frequency_hz).abs() < 0.03 * m.demo_frequency_hz,
        "{tag}: learned {} Hz",
        m.learned_frequency_hz
    );
    // Phases in order, every transition with a reason.
    let names: Vec<&str> = m.transitions.iter().map(|t| t.2.as_str()).collect();
    assert_eq!(
        &names[..3],
        &["reproduce", "seek-contact", "adapt"],
        "{tag}: {names:?}"
    );
    assert!(m.transitions.iter().all(|t| !t.3.is_empty()));
}

/// Runs `sc`, printing its final force error under `tag`; panics with
/// `tag` if the run fails.
fn run_tagged(sc: &Scenario, tag: &str) -> RunResult {
    let r = run_scenario(sc, None).unwrap_or_else(|e| panic!("{tag}: {e}"));
    eprintln!(
        "{tag}: final {:.3} N mean, {:.3} N RMS",
        r.metrics.final_.force_mean_error_n, r.metrics.final_.force_rms_error_n
    );
    r
}

#[test]
fn lwr4_holds_6n_on_flat_tilted_and_curved_surfaces() {
    for surface in [
        SurfaceSpec::Flat,
        SurfaceSpec::Tilted { degrees: 10.0 },
        SurfaceSpec::Curved { radius_m: 0.5 },
    ] {
        let r = run(
            RobotModel::KukaLwr4,
            surface,
            Method::ChangeReference,
            CoachSpec::None,
        );
        check_force(&r, 0.5, 1.0);
    }
}

/// Issue 13: `step:H` diverged at t = 0.002 s and `curved:5`…`curved:10`
/// at 20.3 s on the LWR-4 (the simulated table reached through `link_1`).
/// Two adaptation periods only (~25 s simulated each, the demonstration
/// included): every run ends on its own and holds the force targets.
#[test]
fn lwr4_runs_steps_and_large_radii() {
    for surface in [
        SurfaceSpec::Step { height_m: 0.02 },
        SurfaceSpec::Step { height_m: -0.02 },
        SurfaceSpec::Curved { radius_m: 10.0 },
    ] {
        let mut sc = Scenario::new(RobotModel::KukaLwr4, surface, Method::ChangeReference);
        sc.periods = 2;
        let r = run_scenario(&sc, None).unwrap_or_else(|e| panic!("{surface}: {e}"));
        let m = &r.metrics;
        let f = &m.final_;
        assert!(m.aborted.is_none(), "{surface}: {:?}", m.aborted);
        assert!(
            f.force_mean_error_n <= 0.5 && f.force_rms_error_n <= 1.0,
            "{surface}: mean |F-F0| {:.3} N, RMS {:.3} N",
            f.force_mean_error_n,
            f.force_rms_error_n
        );
        assert!(
            f.contact_fraction >= 0.99,
            "{surface}: contact {:.3}",
            f.contact_fraction
        );
    }
}

#[test]
fn the_three_methods_on_the_tilted_surface() {
    let tilted = SurfaceSpec::Tilted { degrees: 10.0 };
    let derived = run(
        RobotModel::KukaLwr4,
        tilted,
        Method::Derived,
        CoachSpec::None,
    );
    check_force(&derived, 0.5, 1.0);
    // Direct keeps a residual error (Table 1: "will not completely cancel out
    // the error due to the delay of integration"): a looser mean bound.
    let direct = run(
        RobotModel::KukaLwr4,
        tilted,
        Method::Direct,
        CoachSpec::None,
    );
    check_force(&direct, 0.7, 1.0);
    // Which of the two is lower after 15 periods depends on how fast each
    // learns (at λ = 0.998 Direct's 0.16 N RMS is below Derived's 0.32 N);
    // Table 1's claim, that Derived cancels the error and Direct keeps a
    // residual, is a steady-state one: crates/adapt/tests/fig2_experiment.rs.
}

/// On a 15° tilt only the uphill end touches at first. The downhill end,
/// off the surface, is adapted by the law at its own phases (its force error
/// is F_0) instead of seeking: seeking there folded each new approach into
/// the whole period and pressed the uphill end harder at every touch, which
/// stopped ARMAR-III with Direct at the 30 N limit (peaks of 14-18 N after
/// period 3 on the other arms).
#[test]
fn a_steep_tilt_is_adapted_without_pressing_the_uphill_end() {
    let r = run(
        RobotModel::Armar3,
        SurfaceSpec::Tilted { degrees: 15.0 },
        Method::Direct,
        CoachSpec::None,
    );
    assert!(r.metrics.aborted.is_none(), "{:?}", r.metrics.aborted);
    check_force(&r, 0.5, 1.0);
    let peak = r.metrics.task.max_peak_after_period_3_n.unwrap();
    assert!(peak <= 2.0 * 6.0 + 0.5, "peak after period 3: {peak} N");
}

/// Direct learns the force error period after period (iterative learning):
/// applied at the current phase, a harmonic whose response lags by more than
/// a quarter period grows, and on the LWR-4 the force limit stopped the run
/// after 70 periods (error 0.15 N at period 12, 9 N at period 69). With the
/// error low-passed and given to the phase that caused it, the error keeps
/// shrinking.
#[test]
fn direct_stays_stable_over_a_hundred_periods() {
    let mut sc = Scenario::new(RobotModel::KukaLwr4, SurfaceSpec::Flat, Method::Direct);
    sc.coach = CoachSpec::None;
    sc.periods = 100;
    let r = run_scenario(&sc, None).unwrap();
    let m = &r.metrics;
    assert!(m.aborted.is_none(), "{:?}", m.aborted);
    let rms: Vec<f64> = m.periods.iter().map(|p| p.force_rms_error_n).collect();
    assert!(rms.len() >= 100, "{} periods", rms.len());
    let mean = |a: usize, b: usize| rms[a..b].iter().sum::<f64>() / (b - a) as f64;
    let (early, late) = (mean(15, 25), mean(90, 100));
    assert!(
        late < 0.1 && late <= early + 0.01,
        "the force error grew from {early} N to {late} N"
    );
}

#[test]
fn the_feedback_share_shrinks_as_the_feedforward_learns() {
    // §6: the first period after contact needs the feedback; at the end the
    // learned feed-forward alone is nearly as good as feedback + feed-forward.
    let r = run(
        RobotModel::KukaLwr4,
        SurfaceSpec::Tilted { degrees: 10.0 },
        Method::ChangeReference,
        CoachSpec::None,
    );
    let p = &r.metrics.periods;
    assert!(p[0].force_rms_error_n > 2.0 * r.metrics.final_.force_rms_error_n);
    let ff = r.metrics.final_.feedforward_only_force_rms_error_n;
    assert!(
        ff < 1.5 * r.metrics.final_.force_rms_error_n + 0.1,
        "feed-forward alone {ff} N"
    );
}

#[test]
fn armar3_in_position_mode_and_cbi_in_impedance_mode() {
    for robot in [RobotModel::Armar3, RobotModel::Cbi] {
        let r = run(
            robot,
            SurfaceSpec::Tilted { degrees: 10.0 },
            Method::ChangeReference,
            CoachSpec::None,
        );
        check_force(&r, 0.5, 1.0);
    }
}

#[test]
fn force_coaching_changes_the_pushed_part_and_it_stays() {
    // Figs. 8–9: pushes across the wipe at 15–35 % of the period for 4 periods.
    let r = run(
        RobotModel::KukaLwr4,
        SurfaceSpec::Tilted { degrees: 10.0 },
        Method::ChangeReference,
        CoachSpec::Force,
    );
    let c = &r.metrics.coaching;
    assert!(c.change_inside_m > 0.01, "inside {} m", c.change_inside_m);
    assert!(
        c.change_outside_m < 0.2 * c.change_inside_m,
        "outside {} m vs inside {} m",
        c.change_outside_m,
        c.change_inside_m
    );
    assert!(r.metrics.transitions.iter().any(|t| t.2 == "coach"));
    assert!(r.metrics.aborted.is_none());
}

/// Fig. 8 right, eq. (32): the same pushes on an arm compliant across the
/// wipe, learned from its displacement. The pushed part of the period moves
/// by at least 15 mm, the rest by less than 2 mm (over the whole period);
/// a position-controlled arm, which does not give way, is refused.
#[test]
fn position_error_coaching_moves_the_pushed_part_only() {
    for (robot, surface) in [
        (RobotModel::KukaLwr4, SurfaceSpec::Flat),
        (RobotModel::Cbi, SurfaceSpec::Tilted { degrees: 10.0 }),
    ] {
        let r = run(
            robot,
            surface,
            Method::ChangeReference,
            CoachSpec::PositionError,
        );
        let c = &r.metrics.coaching;
        assert!(
            c.change_inside_m >= 0.015,
            "{robot:?} {surface}: inside {} m",
            c.change_inside_m
        );
        assert!(
            c.change_outside_m < 0.002,
            "{robot:?} {surface}: outside {} m",
            c.change_outside_m
        );
        // Coaching moved the motion towards +x, where the coach pushed.
        assert!(c.pull_shift_m > 0.0, "{}", c.pull_shift_m);
        assert!(r.metrics.transitions.iter().any(|t| t.2 == "coach"));
        check_force(&r, 0.5, 1.0);
    }
    let mut sc = Scenario::new(
        RobotModel::Armar3,
        SurfaceSpec::Flat,
        Method::ChangeReference,
    );
    sc.coach = CoachSpec::PositionError;
    let e = sc.validate().unwrap_err().to_string();
    assert!(e.contains("position-controlled"), "{e}");
    assert!(run_scenario(&sc, None).is_err());
}

/// Fig. 10: "the new motion pattern was switched back to the original
/// motion pattern". After the coach has changed the motion by at least
/// 10 mm (the force coach's pushes; the gesture session's pull, pointing
/// and open hand), a restore brings the limit cycle within 1 mm of the one
/// before coaching over the whole period (in the table's plane; z is the
/// force law's), the contact force holds, and the log says so.
#[test]
fn after_coaching_a_restore_brings_back_the_original_pattern() {
    for coach in [CoachSpec::Force, CoachSpec::Gesture] {
        let dir = std::env::temp_dir().join(format!(
            "perimo-wipe-restore-{}-{}",
            coach.name(),
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        let mut sc = Scenario::new(
            RobotModel::KukaLwr4,
            SurfaceSpec::Tilted { degrees: 10.0 },
            Method::ChangeReference,
        );
        sc.coach = coach;
        sc.periods = 8;
        sc.restore_after_coaching = true;
        sc.out_dir = Some(dir.clone());
        let r = run_scenario(&sc, None).unwrap();
        assert!(r.metrics.aborted.is_none(), "{:?}", r.metrics.aborted);
        let c = &r.metrics.coaching;
        let coached = c.coached_distance_m.unwrap();
        let restored = c.restored_distance_m.unwrap();
        eprintln!(
            "{}: coaching moved the motion {:.1} mm; restored: {restored:.1e} m from the original",
            coach.name(),
            1e3 * coached
        );
        assert!(coached >= 0.010, "{}: coached {coached} m", coach.name());
        assert!(
            restored <= 0.001,
            "{}: restored {restored} m from the original",
            coach.name()
        );
        let t = c.restored_at_s.expect("there was an original to restore");
        // The contact holds after the restore: the last period's force.
        let last = r.metrics.periods.last().unwrap();
        assert!(last.force_mean_error_n < 1.0, "{last:?}");
        assert!(last.contact_fraction > 0.99, "{last:?}");
        assert!(r.time.last().unwrap() > &t);
        // The log: the restore on /coach.
        let log = perimo_log::reader::read_columns(&dir.join("run.mcap")).unwrap();
        let topic = log.get("/coach").expect("a /coach topic");
        let perimo_log::reader::Column::Texts(source) =
            &topic.iter().find(|(k, _)| k == "source").unwrap().1
        else {
            panic!("source is not text");
        };
        assert_eq!(source.iter().filter(|s| *s == "restore").count(), 1);
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap())
                .unwrap();
        assert!(m["coaching"]["restored_distance_m"].as_f64().unwrap() <= 0.001);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// Fig. 12's coaching: one finger moved the centre 5 cm along +y, the open
/// hand slowed the motion to about half, the pull moved it towards the
/// coach, and only in its part of the period.
fn check_gesture_coaching(r: &RunResult) {
    let c = &r.metrics.coaching;
    assert!(
        (c.goal_shift_m[1] - 0.05).abs() < 0.005,
        "goal moved {:?}",
        c.goal_shift_m
    );
    assert!(c.goal_shift_m[0].abs() < 0.005);
    assert!(
        (0.45..0.6).contains(&c.slow_down_ratio),
        "slowest {:.2} of the learned frequency",
        c.slow_down_ratio
    );
    assert!(
        c.pull_shift_m > 0.002,
        "the pull moved the motion {} m towards the coach",
        c.pull_shift_m
    );
    // The pull acted on part of the period: the rest changed far less.
    assert!(
        c.change_outside_m < 0.2 * c.change_inside_m,
        "outside {} m vs inside {} m",
        c.change_outside_m,
        c.change_inside_m
    );
}

#[test]
fn gestures_pull_move_the_centre_and_slow_down() {
    // Fig. 12 (ARMAR-III): the pull moves the motion towards the coach (+x),
    // one finger moves the centre 5 cm along +y, the open hand halves the speed.
    let r = run(
        RobotModel::Armar3,
        SurfaceSpec::Flat,
        Method::ChangeReference,
        CoachSpec::Gesture,
    );
    check_gesture_coaching(&r);
    // And the frequency came back after the open hand.
    let last = *r.frequency_hz.last().unwrap();
    assert!((last - r.metrics.learned_frequency_hz).abs() < 0.02 * r.metrics.learned_frequency_hz);
}

/// Issue 16: the gesture field keeps the falloff of (31) end to end. The
/// coach's field centre 0.1 m beyond the end of the stroke changes the
/// learned motion by at least 15 mm in the part of the period where the
/// field acted and by less than 2 mm elsewhere (over the whole period); one
/// 0.6 m away changes it by less than 2 mm anywhere.
#[test]
fn a_near_hand_coaches_its_part_of_the_period_and_a_far_one_nothing() {
    for robot in [RobotModel::Armar3, RobotModel::KukaLwr4] {
        let mut by_reach = vec![];
        for reach in [0.1, 0.6] {
            let mut sc = Scenario::new(robot, SurfaceSpec::Flat, Method::ChangeReference);
            sc.coach = CoachSpec::Gesture;
            sc.gesture_reach_m = reach;
            let r = run_scenario(&sc, None).unwrap();
            assert!(r.metrics.aborted.is_none(), "{:?}", r.metrics.aborted);
            let c = r.metrics.coaching;
            eprintln!(
                "{robot:?}, field centre {reach} m beyond the stroke: {:.2} mm inside the coached part ({:.0} % of the period), {:.2} mm outside, pull {:.2} mm",
                c.change_inside_m * 1e3,
                c.coached_fraction * 100.0,
                c.change_outside_m * 1e3,
                c.pull_shift_m * 1e3
            );
            by_reach.push(c);
        }
        let (near, far) = (&by_reach[0], &by_reach[1]);
        // The field acted on part of the period (the stroke away from the
        // hand), not all of it.
        assert!(
            (0.2..0.8).contains(&near.coached_fraction),
            "{robot:?}: coached part {} of the period",
            near.coached_fraction
        );
        assert!(
            near.change_inside_m >= 0.015,
            "{robot:?}: the near hand changed its part by {} m",
            near.change_inside_m
        );
        assert!(
            near.change_outside_m < 0.002,
            "{robot:?}: the near hand changed the rest by {} m",
            near.change_outside_m
        );
        let far_change = far.change_inside_m.max(far.change_outside_m);
        assert!(
            far_change < 0.002,
            "{robot:?}: the far hand changed the motion by {far_change} m"
        );
    }
}

/// Tracked hands without a recognised gesture change nothing: the same hand
/// beside the stroke, shown with no gesture, moves the learned motion by
/// less than 1 mm (pointing still moves the centre afterwards).
#[test]
fn a_hand_without_a_gesture_changes_nothing() {
    let mut sc = Scenario::new(
        RobotModel::KukaLwr4,
        SurfaceSpec::Flat,
        Method::ChangeReference,
    );
    sc.coach = CoachSpec::Gesture;
    sc.gesture_held = perimo_adapt::GestureKind::None;
    let r = run_scenario(&sc, None).unwrap();
    assert!(r.metrics.aborted.is_none(), "{:?}", r.metrics.aborted);
    let c = &r.metrics.coaching;
    let moved = c.change_inside_m.max(c.change_outside_m);
    eprintln!(
        "a hand without a gesture moved the motion {:.3} mm",
        moved * 1e3
    );
    assert!(
        moved < 0.001,
        "a hand without a gesture moved the motion {moved} m"
    );
    assert!(
        (c.goal_shift_m[1] - 0.05).abs() < 0.005,
        "{:?}",
        c.goal_shift_m
    );
    let mut bad = sc.clone();
    bad.gesture_held = perimo_adapt::GestureKind::OpenHand;
    assert!(run_scenario(&bad, None).is_err());
}

/// Fig. 7: a sinusoidal reference force, 6 N ± 2 N over the period
/// (`force_modulation` = 1/3), learned by Direct on an arm: after the
/// adaptation the force follows it with an RMS error of at most 0.5 N, and
/// it does swing by about ±2 N (not a constant 6 N).
#[test]
fn direct_follows_a_sinusoidal_reference_force() {
    for robot in [RobotModel::KukaLwr4, RobotModel::Armar3] {
        let mut sc = Scenario::new(robot, SurfaceSpec::Flat, Method::Direct);
        sc.controller.force_modulation = 2.0 / 6.0;
        let r = run_scenario(&sc, None).unwrap();
        let m = &r.metrics;
        assert!(m.aborted.is_none(), "{robot:?}: {:?}", m.aborted);
        let f = &m.final_;
        // The last adaptation period's force: its swing.
        let t_end = r
            .time
            .iter()
            .zip(&r.phase)
            .filter(|(_, p)| **p == perimo_controller::Phase::Adapt)
            .map(|(t, _)| *t)
            .fold(0.0, f64::max);
        let period = 1.0 / m.learned_frequency_hz;
        let last: Vec<f64> = r
            .time
            .iter()
            .zip(&r.force)
            .filter(|(t, _)| **t > t_end - period && **t <= t_end)
            .map(|(_, f)| *f)
            .collect();
        let (lo, hi) = last
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
        eprintln!(
            "{robot:?}, Direct, 6 N ± 2 N: final RMS error {:.3} N, mean |error| {:.3} N, force {lo:.2}-{hi:.2} N over the last period",
            f.force_rms_error_n, f.force_mean_error_n
        );
        assert!(
            f.force_rms_error_n <= 0.5,
            "{robot:?}: RMS {} N",
            f.force_rms_error_n
        );
        assert!(
            hi - lo > 3.0 && hi - lo < 5.0,
            "{robot:?}: the force swung {lo}-{hi} N"
        );
    }
}

#[test]
fn the_marker_field_coaches_where_the_markers_are() {
    let r = run(
        RobotModel::KukaLwr4,
        SurfaceSpec::Flat,
        Method::ChangeReference,
        CoachSpec::Markers,
    );
    // The hand is held still beyond the +y end of the stroke: the field
    // (27) acts where the tool comes within its 10 cm, only part of the
    // period, and moves that part along +x.
    // (7.7 mm inside and 0.1 mm outside on the flat table: the hand 3.2 cm
    // from the path's end.)
    let c = &r.metrics.coaching;
    assert!(c.change_inside_m > 0.005, "inside {} m", c.change_inside_m);
    assert!(
        c.change_outside_m < 0.002 && c.change_outside_m < 0.1 * c.change_inside_m,
        "outside {} m (inside {} m)",
        c.change_outside_m,
        c.change_inside_m
    );
    assert!(
        (0.2..0.6).contains(&c.coached_fraction),
        "coached {} of the period",
        c.coached_fraction
    );
    assert!(c.pull_shift_m > 0.0);
}

#[test]
fn a_run_writes_metrics_skill_and_a_readable_mcap() {
    let dir = std::env::temp_dir().join(format!("perimo-wipe-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut sc = Scenario::new(
        RobotModel::KukaLwr4,
        SurfaceSpec::Flat,
        Method::ChangeReference,
    );
    sc.out_dir = Some(dir.clone());
    sc.periods = 4;
    let r = run_scenario(&sc, None).unwrap();
    // metrics.json has the documented keys.
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    for key in [
        "robot",
        "surface",
        "method",
        "rate_hz",
        "force_target_n",
        "demo_frequency_hz",
        "learned_frequency_hz",
        "periods",
        "final",
        "coaching",
        "deadline_misses",
        "control_step_us",
    ] {
        assert!(m.get(key).is_some(), "metrics.json lacks `{key}`");
    }
    for key in [
        "index",
        "phase",
        "force_mean_error_n",
        "force_rms_error_n",
        "contact_fraction",
        "peak_force_n",
    ] {
        assert!(
            m["periods"][0].get(key).is_some(),
            "periods[0] lacks `{key}`"
        );
    }
    for key in [
        "force_mean_error_n",
        "force_rms_error_n",
        "contact_fraction",
        "feedforward_only_force_rms_error_n",
    ] {
        assert!(m["final"][key].is_number(), "final.{key}");
    }
    for key in ["median", "p99", "max"] {
        assert!(m["control_step_us"][key].as_f64().unwrap() > 0.0);
    }
    // The skill replays.
    let skill = perimo_dmp::Skill::load(dir.join("skill.json")).unwrap();
    assert_eq!(skill, r.skill);
    // The MCAP log: every topic, with messages.
    let bytes = std::fs::read(dir.join("run.mcap")).unwrap();
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        *counts.entry(msg.channel.topic.clone()).or_default() += 1;
    }
    for topic in [
        "/tool/pose",
        "/tool/desired_pose",
        "/force",
        "/phase",
        "/log",
        "/dmp/weights",
        "/adaptation",
        "/scene",
        "/scene/learned_path",
        "/joint_states",
        "/tf",
        "/robot_description",
    ] {
        assert!(
            counts.get(topic).copied().unwrap_or(0) > 0,
            "no messages on {topic}: {counts:?}"
        );
    }
    check_robot_in_log(&bytes);
    // Phase transitions are in the log with their reason.
    let log: Vec<String> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter_map(|m| m.ok())
        .filter(|m| m.channel.topic == "/log")
        .map(|m| String::from_utf8_lossy(&m.data).to_string())
        .collect();
    assert!(log.iter().any(|l| l.contains("contact found")), "{log:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The arm in a wipe's log: every `/tf` has a transform to each link of
/// the URDF, away from the origin where the link is not at the base; the
/// URDF on `/robot_description` once and attached, with the scenario and
/// the skill; and the `perimo` metadata record with what identifies the run.
fn check_robot_in_log(bytes: &[u8]) {
    const LINKS: [&str; 12] = perimo_sim::LINK_NAMES;
    let descriptions = mcap::MessageStream::new(bytes)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/robot_description")
        .count();
    assert_eq!(descriptions, 1);
    let mut tf_count = 0;
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/tf" {
            continue;
        }
        tf_count += 1;
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        let tfs = v["transforms"].as_array().unwrap();
        for link in LINKS {
            let tf = tfs
                .iter()
                .find(|t| t["child_frame_id"] == link)
                .unwrap_or_else(|| panic!("no transform to {link} in {v}"));
            assert_eq!(tf["timestamp"], tfs[0]["timestamp"]);
            let parent = tf["parent_frame_id"].as_str().unwrap();
            let expected_parent = match link {
                "base_link" => "world".to_owned(),
                "link_1" => "base_link".to_owned(),
                "flange" => "link_7".to_owned(),
                "ft_sensor" => "flange".to_owned(),
                "sponge" => "ft_sensor".to_owned(),
                "tool_tip" => "sponge".to_owned(),
                l => format!("link_{}", l[5..].parse::<u32>().unwrap() - 1),
            };
            assert_eq!(parent, expected_parent, "{link}");
        }
        assert_eq!(tfs.len(), LINKS.len());
    }
    assert!(tf_count > 100, "{tf_count} /tf messages");
    let summary = mcap::read::Summary::read(bytes).unwrap().unwrap();
    let meta = mcap::read::metadata(bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "perimo");
    for key in [
        "robot",
        "surface",
        "method",
        "rate_hz",
        "force_target_n",
        "seed",
        "perimo_version",
        "wall_clock_start",
    ] {
        assert!(
            meta.metadata.contains_key(key),
            "metadata lacks {key}: {meta:?}"
        );
    }
    assert_eq!(meta.metadata["robot"], "kuka-lwr4");
    assert_eq!(meta.metadata["method"], "change-reference");
    let mut names: Vec<String> = summary
        .attachment_indexes
        .iter()
        .map(|i| i.name.clone())
        .collect();
    names.sort();
    assert_eq!(names, ["kuka_lwr4.urdf", "scenario.json", "skill.json"]);
}

/// Issue 17's metrics of a coached run agree with its per-period table
/// (`periods`): the adaptation is every period but the last 8 (the
/// feed-forward check, 4 coached periods, 3 after coaching).
#[test]
fn time_to_task_agrees_with_the_period_table() {
    use perimo_runtime::stats::{PeriodWatch, Settling};
    let r = run(
        RobotModel::KukaLwr4,
        SurfaceSpec::Flat,
        Method::ChangeReference,
        CoachSpec::Force,
    );
    let m = &r.metrics;
    let t = &m.task;
    assert!(m.aborted.is_none(), "{:?}", m.aborted);
    let n = m.periods.len();
    assert!(n >= 8 + 15, "{n} periods");
    let (adaptation, after) = (&m.periods[..n - 8], &m.periods[n - 3..]);
    // The adaptation has the 15 periods it was asked for (more if contact
    // was lost); its last is the `final` block's.
    assert!(adaptation.len() >= 15);
    let last = adaptation.last().unwrap();
    assert!((last.force_mean_error_n - m.final_.force_mean_error_n).abs() < 0.05);
    let k = t
        .periods_to_force_tolerance
        .expect("flat: within the tolerance");
    assert!(
        adaptation[k..].iter().all(|p| p.within_force_tolerance()),
        "{k}"
    );
    assert!(k == 0 || !adaptation[k - 1].within_force_tolerance(), "{k}");
    // The first demonstration sample is at t = 0.
    assert_eq!(t.time_to_task_s, Some(adaptation[k].start_s));
    assert!(adaptation[k].start_s > m.transitions[2].0 - 1e-9);
    let rec = Settling::of(after.iter().map(|p| p.within_force_tolerance()));
    assert_eq!(t.recovery_periods_after_coaching, rec);
    let peak = adaptation
        .iter()
        .chain(after)
        .filter(|p| p.index > 3)
        .map(|p| p.peak_force_n)
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(t.max_peak_after_period_3_n, Some(peak));
    assert_eq!(
        PeriodWatch::of(adaptation).periods_to_force_tolerance(),
        Some(k)
    );
    assert_eq!(
        t.first_contact_peak_n,
        Some(m.final_.first_contact_peak_force_n)
    );
    // Locked before the demonstration ended (the first transition), in
    // the person's periods (0.8 Hz ± 3 %), and soon: issue 17's target is 5
    // periods (benches/time_to_task.py; 3.1–4.0 measured), this bound 6. The
    // demonstration ends within 9 periods (6.2 measured; it took 16 before).
    let demo_end_s = m.transitions[0].0;
    let text = perimo_runtime::wipe::summary_table(m, None);
    let lock = t
        .demo_periods_to_lock
        .expect("the oscillator locked to the person");
    assert!(
        lock > 0.0 && lock < demo_end_s * 0.8 * 1.03,
        "{lock} periods, demo {demo_end_s} s"
    );
    assert!(lock <= 6.0, "locked after {lock} periods");
    assert!(
        demo_end_s * 0.8 * 1.03 < 9.0,
        "the demonstration took {demo_end_s} s"
    );
    assert!(
        text.contains(&format!("after {lock:.1} demonstration periods")),
        "{text}"
    );
    // The summary says them.
    assert!(text.contains(&format!("from period {k} on")), "{text}");
}

/// `metrics.json` of two runs against the files checked in when the root
/// crate was split into crates (tests/data/): everything but the timing
/// fields (wall clock, step times, deadline misses, and the log records the
/// logger thread did not drain in time) must stay as it was. A change that
/// means to change these numbers regenerates the files and says why.
#[test]
fn metrics_match_the_checked_in_reference() {
    let timing = [
        "wall_s",
        "control_step_us",
        "deadline_misses",
        "log_records_dropped",
    ];
    let strip = |mut v: serde_json::Value| {
        for k in timing {
            v.as_object_mut().expect("an object").remove(k);
        }
        v
    };
    let default = {
        // `perimo wipe` with no options.
        let mut sc = Scenario::new(
            RobotModel::KukaLwr4,
            SurfaceSpec::Tilted { degrees: 10.0 },
            Method::ChangeReference,
        );
        sc.coach = CoachSpec::Force;
        sc
    };
    let gesture = {
        // --robot armar3 --surface curved:0.5 --method derived --coach gesture
        let mut sc = Scenario::new(
            RobotModel::Armar3,
            SurfaceSpec::Curved { radius_m: 0.5 },
            Method::Derived,
        );
        sc.coach = CoachSpec::Gesture;
        sc
    };
    for (sc, file) in [
        (default, "wipe_default.metrics.json"),
        (gesture, "wipe_armar3_curved_derived_gesture.metrics.json"),
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(file);
        let reference: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let got = serde_json::to_value(run_scenario(&sc, None).unwrap().metrics).unwrap();
        let (reference, got) = (strip(reference), strip(got));
        if got != reference {
            let keys = reference.as_object().unwrap().keys();
            let differ: Vec<_> = keys
                .filter(|k| got[k.as_str()] != reference[k.as_str()])
                .collect();
            panic!("{file}: metrics differ in {differ:?}");
        }
    }
}

/// Published arms from their unmodified URDF files (example-robot-data:
/// Franka Panda, Universal Robots UR5 with 6 joints, Kinova Jaco 2 with 6
/// joints of which 3 continuous): placed by the simulator, they wipe the
/// flat, the 10° tilted and the curved surface with the presets' targets,
/// and force coaching changes the motion inside the coached part only.
#[test]
fn published_arms_wipe_flat_tilted_and_curved_surfaces() {
    use perimo_test_support::arms::PUBLISHED_ARMS;
    let arms = PUBLISHED_ARMS.iter().filter(|a| a.name != "xarm7");
    for a in arms {
        let robot: perimo_sim::Robot =
            perimo_sim::ArmSpec::new(a.urdf_path(), a.base_link, a.flange_link).into();
        for (surface, coach) in [
            (SurfaceSpec::Flat, CoachSpec::Force),
            (SurfaceSpec::Tilted { degrees: 10.0 }, CoachSpec::None),
            (SurfaceSpec::Curved { radius_m: 0.5 }, CoachSpec::None),
        ] {
            let mut sc = Scenario::new(robot.clone(), surface, Method::ChangeReference);
            sc.coach = coach;
            let r = run_scenario(&sc, None).unwrap_or_else(|e| panic!("{} {surface}: {e}", a.name));
            check_force(&r, 0.5, 1.0);
            assert_eq!(
                r.metrics.robot,
                a.file.rsplit('/').next().unwrap().trim_end_matches(".urdf")
            );
            if coach == CoachSpec::Force {
                let c = &r.metrics.coaching;
                assert!(
                    c.change_inside_m > 0.01,
                    "{}: inside {} m",
                    a.name,
                    c.change_inside_m
                );
                assert!(
                    c.change_outside_m < 0.2 * c.change_inside_m,
                    "{}: outside {} m vs inside {} m",
                    a.name,
                    c.change_outside_m,
                    c.change_inside_m
                );
            }
        }
    }
}

/// Published arms under a joint position servo (`--control joint-position`):
/// the commands go through IK, for the 6-joint UR5 as for the 7-joint
/// Panda; they hold the force on the tilted table and the UR5 is coached
/// by force on the flat one.
#[test]
fn published_arms_under_joint_position_control() {
    use perimo_test_support::arms::PUBLISHED_ARMS;
    for (name, surface, coach) in [
        (
            "ur5",
            SurfaceSpec::Tilted { degrees: 10.0 },
            CoachSpec::None,
        ),
        ("ur5", SurfaceSpec::Flat, CoachSpec::Force),
        (
            "panda",
            SurfaceSpec::Tilted { degrees: 10.0 },
            CoachSpec::None,
        ),
    ] {
        let a = PUBLISHED_ARMS.iter().find(|a| a.name == name).unwrap();
        let mut spec = perimo_sim::ArmSpec::new(a.urdf_path(), a.base_link, a.flange_link);
        spec.control = perimo_sim::ArmControl::JointPosition;
        let mut sc = Scenario::new(spec, surface, Method::ChangeReference);
        sc.coach = coach;
        let r = run_scenario(&sc, None).unwrap_or_else(|e| panic!("{name} {surface}: {e}"));
        check_force(&r, 0.5, 1.0);
        if coach == CoachSpec::Force {
            let c = &r.metrics.coaching;
            assert!(
                c.change_inside_m > 0.01,
                "{name}: inside {}",
                c.change_inside_m
            );
            assert!(
                c.change_outside_m < 0.002,
                "{name}: outside {}",
                c.change_outside_m
            );
        }
        // Position-error coaching needs an arm that gives way.
        let mut sc = sc.clone();
        sc.coach = CoachSpec::PositionError;
        assert!(sc.validate().is_err());
    }
}

/// Gesture coaching (Fig. 12) on an arm from its published URDF (the Jaco 2:
/// 6 joints, 3 continuous): the pull acts on its part of the period, one
/// finger moves the centre 5 cm along +y, the open hand halves the speed.
#[test]
fn gestures_coach_a_published_arm() {
    let jaco = perimo_test_support::arms::PUBLISHED_ARMS
        .iter()
        .find(|a| a.name == "jaco2")
        .unwrap();
    let robot: perimo_sim::Robot =
        perimo_sim::ArmSpec::new(jaco.urdf_path(), jaco.base_link, jaco.flange_link).into();
    let mut sc = Scenario::new(robot, SurfaceSpec::Flat, Method::ChangeReference);
    sc.coach = CoachSpec::Gesture;
    let r = run_scenario(&sc, None).unwrap();
    check_gesture_coaching(&r);
    assert!(r.metrics.aborted.is_none());
}

/// Issue 17, on the steepest tilt the scenarios accept: only the uphill end
/// touches at first. Direct and Derived go on approaching into the contact
/// until F_0, the part of the stroke not yet touched is brought down to
/// where the touched part says the surface is, and the contact held is
/// not taken for lost while part of the stroke is still off it; Changing
/// the reference converges with its doubled gains. The benchmark
/// (`benches/time_to_task.py`) measured periods 1–5 from contact (7–9
/// before); the bound here is looser for a loaded machine. The tilt's
/// friction and the normal force's horizontal part never look like a
/// coach's push (`--coach none` coached 0.5 s on the 15° tilt before).
#[test]
fn a_15_degree_tilt_is_held_within_a_few_periods_and_never_coached() {
    for method in [Method::ChangeReference, Method::Direct] {
        let r = run(
            RobotModel::KukaLwr4,
            SurfaceSpec::Tilted { degrees: 15.0 },
            method,
            CoachSpec::None,
        );
        let m = &r.metrics;
        check_force(&r, 0.5, 1.0);
        // Direct: 3 periods (5 with the surface fit's deflection bounded
        // at F0 x 0.5 mm/N alone, without its 5 mm floor); Changing the
        // reference 4.
        let most = if method == Method::Direct { 4 } else { 5 };
        let k = m.task.periods_to_force_tolerance;
        assert!(k.is_some_and(|k| k <= most), "{method}: to tolerance {k:?}");
        let peak = m.task.max_peak_after_period_3_n.unwrap();
        assert!(peak <= 2.0 * 6.0, "{method}: peak after period 3: {peak} N");
        let coached: Vec<_> = m.transitions.iter().filter(|t| t.2 == "coach").collect();
        assert!(
            coached.is_empty(),
            "{method}: coached without a coach: {coached:?}"
        );
        let sought = m
            .transitions
            .iter()
            .filter(|t| t.2 == "seek-contact")
            .count();
        assert_eq!(sought, 1, "{method}: {:?}", m.transitions);
    }
}

/// Issue 17: "over 500 periods the error never grows" (the benchmark
/// `benches/long_adaptation.py` runs 500 periods on the grid); here 150 on
/// the 15° tilt, where the surface model and the laws act most, with
/// windows of 25 periods from period 15.
#[test]
fn the_error_does_not_grow_over_long_adaptation() {
    for method in [Method::ChangeReference, Method::Derived] {
        let mut sc = Scenario::new(
            RobotModel::KukaLwr4,
            SurfaceSpec::Tilted { degrees: 15.0 },
            method,
        );
        sc.coach = CoachSpec::None;
        sc.periods = 150;
        let r = run_scenario(&sc, None).unwrap();
        let m = &r.metrics;
        assert!(m.aborted.is_none(), "{method}: {:?}", m.aborted);
        let e: Vec<f64> = m.periods.iter().map(|p| p.force_mean_error_n).collect();
        assert!(e.len() >= 150, "{method}: {} periods", e.len());
        let w: Vec<f64> = (15..150)
            .step_by(25)
            .map(|a| {
                let b = (a + 25).min(150);
                e[a..b].iter().sum::<f64>() / (b - a) as f64
            })
            .collect();
        for i in 1..w.len() {
            let best = w[..i].iter().copied().fold(f64::INFINITY, f64::min);
            assert!(
                w[i] <= best + 0.1 && w[i] < 0.5,
                "{method}: the error grew: windows {w:?}"
            );
        }
        let peak = m.task.max_peak_after_period_3_n.unwrap();
        assert!(peak <= 2.0 * 6.0 + 0.5, "{method}: peak {peak} N");
    }
}

/// The regression's forgetting factors are per cycle at 500 Hz and the
/// controller rescales them to its rate (`ControllerConfig::forgetting_per_cycle`):
/// with the same λ per cycle at 2 kHz the default wipe (Changing the
/// reference, 10° tilt, the force coach) rang at 3.8 N mean |F − F₀|, and
/// Direct and Derived ended on the force limit; at 100 Hz it was 0.71 N.
/// Now every rate holds the force as 500 Hz does.
#[test]
fn the_force_is_held_at_the_lowest_and_highest_control_rates() {
    for (rate, robot, surface, method, coach) in [
        (
            2000.0,
            RobotModel::KukaLwr4,
            SurfaceSpec::Tilted { degrees: 10.0 },
            Method::ChangeReference,
            CoachSpec::Force,
        ),
        (
            2000.0,
            RobotModel::KukaLwr4,
            SurfaceSpec::Tilted { degrees: 10.0 },
            Method::Derived,
            CoachSpec::None,
        ),
        (
            2000.0,
            RobotModel::Armar3,
            SurfaceSpec::Tilted { degrees: 15.0 },
            Method::Direct,
            CoachSpec::None,
        ),
        (
            100.0,
            RobotModel::KukaLwr4,
            SurfaceSpec::Tilted { degrees: 10.0 },
            Method::ChangeReference,
            CoachSpec::Force,
        ),
    ] {
        let mut sc = Scenario::new(robot, surface, method);
        sc.coach = coach;
        sc.controller.rate_hz = rate;
        let r = run_tagged(&sc, &format!("{rate} Hz {robot:?} {surface} {method}"));
        check_force(&r, 0.5, 1.0);
    }
}

/// High forces on tilts. The LWR-4 on the 12° tilt at 30 N: Direct ended
/// at 1.27 N mean error, a 7 Hz ripple its weights had learned from the
/// approach of the touched surface switching on and off with the
/// contact's ring, and Changing the reference hit the force limit 1.3 s
/// after contact (its approach jumped the reference 35 mm down); now
/// 0.13 N and 0.21 N. The CB-i on the 15° tilt at 35 N, Direct: the
/// approach's target, scaled from the impedance's lag while it moved the
/// command, dropped the command into the force limit; now 0.27 N.
#[test]
fn high_forces_on_tilts_are_held_without_a_ripple_or_a_plunge() {
    for (robot, degrees, force, method) in [
        (RobotModel::KukaLwr4, 12.0, 30.0, Method::Direct),
        (RobotModel::KukaLwr4, 12.0, 30.0, Method::ChangeReference),
        (RobotModel::Cbi, 15.0, 35.0, Method::Direct),
    ] {
        let mut sc = Scenario::new(robot, SurfaceSpec::Tilted { degrees }, method);
        sc.coach = CoachSpec::None;
        sc.controller.force_target_n = force;
        let r = run_tagged(&sc, &format!("{robot:?} {degrees} deg {force} N {method}"));
        check_force(&r, 0.5, 1.0);
    }
}

/// Every law learns at the phase of the command that caused the force
/// error, one and a half cycles back (`LOOP_DELAY_CYCLES`). Learned at the
/// current phase, Changing the reference's path lagged by 15 ms at 100 Hz
/// and the LWR-4 on the 15° tilt ended at 0.51 N (0.34 N at 500 Hz), now
/// 0.13 N and 0.23 N; Direct at 100 Hz 0.107 N, now 0.076 N.
#[test]
fn the_laws_hold_a_steep_tilt_at_a_low_rate() {
    for (method, rate, bound) in [
        (Method::ChangeReference, 100.0, 0.3),
        (Method::ChangeReference, 500.0, 0.3),
        (Method::Direct, 100.0, 0.095),
    ] {
        let mut sc = Scenario::new(
            RobotModel::KukaLwr4,
            SurfaceSpec::Tilted { degrees: 15.0 },
            method,
        );
        sc.coach = CoachSpec::None;
        sc.controller.rate_hz = rate;
        let tag = format!("{method} {rate} Hz");
        let r = run_tagged(&sc, &tag);
        let f = &r.metrics.final_;
        check_force(&r, 0.5, 1.0);
        assert!(
            f.force_mean_error_n <= bound,
            "{tag}: mean |F-F0| {:.3} N",
            f.force_mean_error_n
        );
    }
}

#[test]
fn the_forgetting_factors_keep_their_memory_in_seconds_at_every_rate() {
    use perimo_controller::{ControllerConfig, FORGETTING_REFERENCE_RATE_HZ, RATE_RANGE_HZ};
    let lambda = 0.998f64;
    for rate in [
        *RATE_RANGE_HZ.start(),
        250.0,
        500.0,
        1000.0,
        *RATE_RANGE_HZ.end(),
    ] {
        let cfg = ControllerConfig::new(Method::Direct, rate);
        let per_cycle = cfg.forgetting_per_cycle(lambda);
        // What is left of a sample after one second.
        let per_second = per_cycle.powf(rate);
        let reference = lambda.powf(FORGETTING_REFERENCE_RATE_HZ);
        assert!(
            (per_second - reference).abs() < 1e-12,
            "{rate} Hz: {per_cycle}"
        );
    }
    // At the reference rate, λ itself (the checked-in metrics stay).
    let cfg = ControllerConfig::new(Method::Direct, FORGETTING_REFERENCE_RATE_HZ);
    assert_eq!(cfg.forgetting_per_cycle(lambda).to_bits(), lambda.to_bits());
}
