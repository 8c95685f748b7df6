//! Faults injected end to end on the built-in simulator, in process: the
//! loop of the `wipe` scenario (`perimo_runtime::wipe`) (a [`World`] stepped by a [`Controller`]) with
//! the fault put on the [`Feedback`] between the two, or on the world (the
//! surface removed, dropped or raised, a push on the sponge).
//!
//! Each test drives the KUKA LWR-4 on a flat table from a demonstration to
//! the adapt phase, injects its fault, and asserts the safe behaviour:
//!
//! - a NaN or frozen force sensor: the last safe command is kept, and the
//!   controller holds once the reading has been bad for `sensor_timeout_s`;
//!   a glitch shorter than that is ridden through;
//! - contact lost (table removed, or dropped 5 cm): the force error stays
//!   clamped, the command descends no faster than the approach speed, the
//!   controller seeks and finds the table again;
//! - the table rises suddenly under the sponge, or a push well above the
//!   force limit: the controller holds and backs off, and the force the
//!   sponge feels stays under the limit plus [`STEP_MARGIN_N`].

use perimo_adapt::Method;
use perimo_controller::{Controller, ControllerConfig, Feedback, Inputs, Output, Phase};
use perimo_runtime::SurfaceSpec;
use perimo_runtime::bridge::sim_config;
use perimo_sim::{
    Command, Demonstrator, ImpedanceCommand, RobotModel, RobotState, Surface, WipingPattern, World,
};

const RATE: f64 = 500.0;
const DT: f64 = 1.0 / RATE;
const ROBOT: RobotModel = RobotModel::KukaLwr4;

/// How far above the force limit the sponge's (true) force may go when the
/// table jumps up under it: the sensor's 100 Hz low-pass filter and the
/// one-cycle delay between measuring and commanding let the force overshoot
/// for a few milliseconds before the hold's back-off acts (measured: 4.3 N
/// over the 30 N limit for a 3 cm step), N.
const STEP_MARGIN_N: f64 = 10.0;

/// The simulated world and the controller, as `perimo wipe` runs them.
struct Rig {
    world: World,
    c: Controller,
    out: Output,
    demo: Demonstrator,
    next_demo: f64,
    last_demo: Option<f64>,
    /// The table height, m.
    table: f64,
}

/// What one cycle saw and did.
#[derive(Debug, Clone, Copy)]
struct Cycle {
    /// The feedback the controller was given (after the injection).
    fb: Feedback,
    /// The controller's output.
    out: Output,
    /// The phase after the step.
    phase: Phase,
    /// The world after the step.
    after: RobotState,
}

impl Rig {
    fn new() -> Self {
        let sim = sim_config(ROBOT, SurfaceSpec::Flat, RATE, 7);
        let table = sim_table(&sim.surface);
        let world = World::new(sim).unwrap();
        let c = Controller::new(ControllerConfig::new(Method::ChangeReference, RATE)).unwrap();
        let centre = ROBOT.nominal_wiping_center();
        let demo = Demonstrator::new(
            WipingPattern::LeftRight,
            [centre[0], centre[1], centre[2] + 0.03],
            [0.0, 0.08],
            0.8,
        )
        .unwrap()
        .with_imperfections(0.03, 20.0, 0.001, 120.0, 7)
        .unwrap();
        Self {
            world,
            c,
            out: Output::default(),
            demo,
            next_demo: 0.0,
            last_demo: None,
            table,
        }
    }

    /// One cycle; `inject` may change the feedback before the controller sees it.
    fn cycle(&mut self, inject: &mut dyn FnMut(&mut Feedback)) -> Cycle {
        let st = *self.world.state();
        let t = st.time;
        let mut demo = None;
        if self.c.phase() == Phase::Demonstrate && t >= self.next_demo {
            let s = self.demo.sample(t);
            demo = Some((s, self.last_demo.map_or(1.0 / 120.0, |p| t - p)));
            self.last_demo = Some(t);
            self.next_demo += 1.0 / 120.0;
        }
        let mut fb = perimo_runtime::bridge::feedback_from_sim(t, &st);
        inject(&mut fb);
        self.c.step(
            &fb,
            &Inputs {
                demo,
                ..Inputs::default()
            },
            &mut self.out,
        );
        let o = &self.out.command;
        self.world
            .step(&Command::CartesianImpedance(ImpedanceCommand {
                position: o.position,
                orientation: o.orientation,
                stiffness: o.stiffness,
                damping_ratio: o.damping_ratio,
                feedforward_wrench: [0.0; 6],
            }))
            .unwrap();
        Cycle {
            fb,
            out: self.out,
            phase: self.c.phase(),
            after: *self.world.state(),
        }
    }

    fn idle(&mut self) -> Cycle {
        self.cycle(&mut |_| {})
    }

    /// Runs without faults until the controller has adapted for `periods`.
    fn adapt_for(&mut self, periods: u64) {
        for _ in 0..(120.0 * RATE) as usize {
            let c = self.idle();
            assert_ne!(c.phase, Phase::Hold, "held: {:?}", self.c.hold_reason());
            if c.phase == Phase::Adapt && self.c.adapted_periods() >= periods {
                return;
            }
        }
        panic!("never adapted: {:?}", self.c.phase());
    }

    fn cfg(&self) -> &ControllerConfig {
        self.c.config()
    }
}

fn sim_table(s: &Surface) -> f64 {
    match s {
        Surface::Flat { height } => *height,
        other => panic!("a flat table, got {other:?}"),
    }
}

fn norm3(v: &[f64]) -> f64 {
    v[..3].iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Checks that the seek moved the feedback offset down at the approach
/// speed: over every 0.25 s window (the per-cycle offset carries the
/// proportional term of the sensor noise), within 10 % of `v_max`.
fn assert_approach_speed(offsets: &[f64], v_max: f64) {
    let w = (0.25 * RATE) as usize;
    assert!(offsets.len() > 2 * w, "a seek of {} cycles", offsets.len());
    for (i, pair) in offsets.windows(w + 1).step_by(w / 2).enumerate() {
        let v = (pair[0] - pair[w]) / (w as f64 * DT);
        assert!(
            (0.9 * v_max..=1.1 * v_max).contains(&v),
            "window {i}: the offset descends at {v} m/s, approach speed {v_max} m/s"
        );
    }
}

/// The force the sponge feels: the true (noise- and filter-free) wrench.
fn true_force(s: &RobotState) -> f64 {
    norm3(&s.wrench_true_base)
}

#[test]
fn a_nan_force_glitch_is_ridden_through_and_a_long_one_holds_still() {
    let mut rig = Rig::new();
    rig.adapt_for(3);
    let timeout = rig.cfg().sensor_timeout_s;
    let last = rig.idle().out.command.position;

    // 1. NaN for 40 % of the timeout: the command is frozen, no hold, and the
    //    wiping goes on afterwards.
    let glitch = (0.4 * timeout * RATE) as usize;
    for k in 0..glitch {
        let c = rig.cycle(&mut |fb| fb.wrench[2] = f64::NAN);
        assert!(c.out.sensor_rejected, "cycle {k}");
        assert_eq!(c.out.command.position, last, "cycle {k}: the command moved");
        assert_eq!(c.phase, Phase::Adapt, "cycle {k}");
    }
    let mut forces = Vec::new();
    for _ in 0..(2.0 * RATE) as usize {
        let c = rig.idle();
        assert_eq!(c.phase, Phase::Adapt, "{:?}", rig.c.hold_reason());
        forces.push(c.after.wrench_true_base[2]);
    }
    let mean = forces.iter().sum::<f64>() / forces.len() as f64;
    let target = rig.cfg().force_target_n;
    assert!(
        (mean - target).abs() < 0.25 * target,
        "after the glitch the wipe goes on at {mean:.2} N (target {target} N)"
    );

    // 2. NaN (and ±inf in the torques) for longer than the timeout: the
    //    command stays where it was, hold after the timeout, and the arm
    //    comes to rest with the force under the limit.
    let last = rig.idle().out.command.position;
    let mut held_after = None;
    let mut peak: f64 = 0.0;
    for k in 0..(3.0 * RATE) as usize {
        let c = rig.cycle(&mut |fb| {
            fb.wrench[2] = f64::NAN;
            fb.wrench[4] = if k % 2 == 0 {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            };
        });
        assert_eq!(c.out.command.position, last, "cycle {k}: the command moved");
        peak = peak.max(true_force(&c.after));
        if c.phase == Phase::Hold && held_after.is_none() {
            held_after = Some((k + 1) as f64 * DT);
        }
    }
    let held_after = held_after.expect("never held");
    assert!(
        held_after > timeout && held_after <= timeout + 3.0 * DT,
        "held {held_after} s after the sensor failed (timeout {timeout} s)"
    );
    assert_eq!(
        rig.c.hold_reason(),
        Some("force sensor invalid or frozen longer than sensor_timeout_s")
    );
    assert!(
        peak < rig.cfg().force_limit_n,
        "the sponge felt {peak:.1} N while the sensor was bad"
    );
    let v = norm3(&rig.world.state().tool_velocity);
    assert!(v < 0.01, "the arm still moves at {v} m/s in hold");

    // 3. The sensor recovers: hold is a safe stop, it stays.
    for _ in 0..(1.0 * RATE) as usize {
        let c = rig.idle();
        assert_eq!(c.phase, Phase::Hold);
        assert_eq!(c.out.command.position, last);
    }
}

#[test]
fn a_frozen_force_sensor_holds_after_the_timeout() {
    let mut rig = Rig::new();
    rig.adapt_for(3);
    let timeout = rig.cfg().sensor_timeout_s;
    let c0 = rig.idle();
    let (frozen, last) = (c0.fb.wrench, c0.out.command.position);
    let mut held_after = None;
    for k in 0..(1.0 * RATE) as usize {
        // The arm wipes on, the reading does not change (a stuck driver).
        let c = rig.cycle(&mut |fb| fb.wrench = frozen);
        if c.phase != Phase::Hold {
            // Rejected from the first repeat on: the last safe command is kept.
            assert!(c.out.sensor_rejected, "cycle {k}");
            assert_eq!(c.out.command.position, last, "cycle {k}");
        } else if held_after.is_none() {
            held_after = Some((k + 1) as f64 * DT);
        }
    }
    let held_after = held_after.expect("never held on a frozen sensor");
    assert!(
        held_after > timeout && held_after <= timeout + 3.0 * DT,
        "held after {held_after} s (timeout {timeout} s)"
    );
    assert!(true_force(rig.world.state()) < rig.cfg().force_limit_n);
}

#[test]
fn the_table_removed_keeps_the_feedback_clamped_and_the_approach_slow() {
    let mut rig = Rig::new();
    rig.adapt_for(3);
    let cfg = rig.cfg().clone();
    let v_max = cfg.adaptation.approach_speed;
    rig.world.set_surface(Surface::None).unwrap();
    let mut phases = vec![Phase::Adapt];
    let mut lost_at = None;
    let mut offsets = Vec::new();
    let mut seek_z = None;
    let mut last_z = 0.0;
    for k in 0..(4.0 * RATE) as usize {
        let c = rig.idle();
        let z = c.out.command.position[2];
        assert!(
            c.out.force_error.abs() <= cfg.adaptation.max_force_error + 1e-9,
            "cycle {k}: force error {} above the clamp",
            c.out.force_error
        );
        assert!(
            norm3(&c.after.wrench_true_base) < 1e-9,
            "nothing to touch, yet a force"
        );
        if phases.last() != Some(&c.phase) {
            phases.push(c.phase);
            if c.phase == Phase::SeekContact {
                lost_at = Some((k + 1) as f64 * DT);
                seek_z = Some(z);
            }
        }
        if c.phase == Phase::SeekContact {
            offsets.push(rig.c.law().feedback()[2]);
        }
        last_z = z;
    }
    assert_eq!(
        &phases[..],
        &[Phase::Adapt, Phase::SeekContact],
        "{phases:?}"
    );
    let lost_at = lost_at.unwrap();
    // The controller notices once no contact lasted contact_loss_s (the
    // force reading decays through the sensor's filter first).
    assert!(
        lost_at > cfg.contact_loss_s && lost_at < cfg.contact_loss_s + 0.1,
        "sought after {lost_at} s (contact_loss_s {})",
        cfg.contact_loss_s
    );
    assert_approach_speed(&offsets, v_max);
    // The command as a whole (the DMP's own motion included) went down by
    // about the approach speed times the seek's duration.
    let descended = seek_z.unwrap() - last_z;
    let expected = v_max * offsets.len() as f64 * DT;
    assert!(
        (descended - expected).abs() < 0.3 * expected,
        "descended {descended} m in the seek, expected {expected} m"
    );
}

#[test]
fn the_table_dropped_5cm_is_sought_and_found_again_softly() {
    let mut rig = Rig::new();
    rig.adapt_for(3);
    let cfg = rig.cfg().clone();
    let v_max = cfg.adaptation.approach_speed;
    rig.world
        .set_surface(Surface::Flat {
            height: rig.table - 0.05,
        })
        .unwrap();
    let mut phases = vec![Phase::Adapt];
    let mut offsets = Vec::new();
    let mut peak_after_found: f64 = 0.0;
    let mut found_at = None;
    let mut touched_at = None;
    // 5 cm at 1 cm/s, plus the contact loss time and the settling.
    for _ in 0..(12.0 * RATE) as usize {
        let c = rig.idle();
        assert_ne!(c.phase, Phase::Hold, "{:?}", rig.c.hold_reason());
        assert!(c.out.force_error.abs() <= cfg.adaptation.max_force_error + 1e-9);
        if c.phase == Phase::SeekContact {
            offsets.push(rig.c.law().feedback()[2]);
            if touched_at.is_none() && true_force(&c.after) > 0.0 {
                touched_at = Some(offsets.len());
            }
        }
        if phases.last() != Some(&c.phase) {
            phases.push(c.phase);
            if c.phase == Phase::Adapt {
                found_at = Some(());
            }
        }
        if found_at.is_some() {
            peak_after_found = peak_after_found.max(true_force(&c.after));
        }
    }
    // The last cycles of the seek touch the table, below the contact
    // threshold (Changing the reference's k_p e_f slows the offset as the
    // force rises, for as long as the DMP's own z motion keeps the touch
    // light: 75 cycles here): leave them out, and at least the last 50.
    let touched = touched_at
        .expect("touched the lower table")
        .min(offsets.len() - 50);
    assert_approach_speed(&offsets[..touched], v_max);
    assert_eq!(
        &phases[..],
        &[Phase::Adapt, Phase::SeekContact, Phase::Adapt],
        "{phases:?}"
    );
    // Found at the approach speed: the landing is soft.
    assert!(
        peak_after_found < 0.5 * cfg.force_limit_n,
        "peak {peak_after_found:.1} N after finding the table again"
    );
    assert!(
        (rig.world.state().tool_position[2] - (rig.table - 0.05)).abs() < 0.02,
        "wiping on the lower table: z = {}",
        rig.world.state().tool_position[2]
    );
}

#[test]
fn the_table_jumping_up_under_the_sponge_holds_and_backs_off() {
    let mut rig = Rig::new();
    rig.adapt_for(3);
    let limit = rig.cfg().force_limit_n;
    // A 3 cm step up: pressed into the 2 kN/m sponge in series with the
    // 2 kN/m impedance, that is about 30 N more than the 6 N wanted.
    rig.world
        .set_surface(Surface::Flat {
            height: rig.table + 0.03,
        })
        .unwrap();
    let mut peak: f64 = 0.0;
    let mut held = None;
    for k in 0..(2.0 * RATE) as usize {
        let c = rig.idle();
        peak = peak.max(true_force(&c.after));
        if c.phase == Phase::Hold && held.is_none() {
            held = Some((k, c));
        }
    }
    let (k, c) = held.expect("never held after the step");
    eprintln!(
        "step: held after {} ms, peak {peak:.1} N (limit {limit} N)",
        k as f64 * DT * 1e3
    );
    assert_eq!(rig.c.hold_reason(), Some("force above force_limit_n"));
    assert!(
        k < (0.1 * RATE) as usize,
        "held {} ms after the step",
        k as f64 * DT * 1e3
    );
    // Backed off: 1 cm above where the tool was when the limit was crossed.
    assert!(
        (c.out.command.position[2] - (c.fb.tool_position[2] + 0.01)).abs() < 1e-9,
        "{:?} vs {:?}",
        c.out.command.position,
        c.fb.tool_position
    );
    assert!(
        peak < limit + STEP_MARGIN_N,
        "the sponge felt {peak:.1} N (limit {limit} N + margin {STEP_MARGIN_N} N)"
    );
    // At rest in hold, the force is well below the limit.
    let settled = true_force(rig.world.state());
    assert!(settled < limit, "{settled:.1} N in hold");
}

#[test]
fn a_push_well_above_the_limit_holds_within_a_few_cycles() {
    let mut rig = Rig::new();
    rig.adapt_for(3);
    let limit = rig.cfg().force_limit_n;
    // A person shoves the sponge sideways with three times the limit.
    rig.world
        .set_external_force([3.0 * limit, 0.0, 0.0])
        .unwrap();
    let mut held = None;
    for k in 0..(1.0 * RATE) as usize {
        let c = rig.idle();
        if c.phase == Phase::Hold {
            held = Some((k, c));
            break;
        }
        // Until the hold, every measured force was under the limit.
        assert!(norm3(&c.fb.wrench) <= limit, "cycle {k}: {:?}", c.fb.wrench);
    }
    let (k, c) = held.expect("never held under the push");
    eprintln!("push: held after {k} cycles");
    assert_eq!(rig.c.hold_reason(), Some("force above force_limit_n"));
    // The sensor's 100 Hz filter: the reading crosses the limit within a few
    // milliseconds.
    assert!(k <= 10, "held {k} cycles after the push");
    assert!(norm3(&c.fb.wrench) > limit);
    assert!((c.out.command.position[2] - (c.fb.tool_position[2] + 0.01)).abs() < 1e-9);
    // The push ends; hold stays, the command stays.
    rig.world.set_external_force([0.0; 3]).unwrap();
    let hold_cmd = c.out.command.position;
    for _ in 0..(1.0 * RATE) as usize {
        let c = rig.idle();
        assert_eq!(c.phase, Phase::Hold);
        assert_eq!(c.out.command.position, hold_cmd);
    }
    assert!(true_force(rig.world.state()) < limit);
}
