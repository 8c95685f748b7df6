//! The controller's safety behaviour (see the README's "Status"): bad force
//! readings keep the last safe command and lead to hold after the timeout,
//! a force above the limit holds, a lost contact sends it back to seeking.

use perimo_adapt::Method;
use perimo_controller::{Controller, ControllerConfig, Feedback, Inputs, Output, Phase};
use perimo_test_support::fixtures::{ElasticTable, step_demo, wipe_demo};

const DT: f64 = 0.002;

/// A point robot on an elastic table (1000 N/m) at `table_z`, driven to the
/// adapt phase; returns the controller, the last position and the time.
fn adapting(table_z: f64) -> (Controller, [f64; 3], f64) {
    let mut c = Controller::new(ControllerConfig::new(Method::ChangeReference, 500.0)).unwrap();
    let mut out = Output::default();
    let mut pos = [0.55, 0.0, table_z + 0.05];
    let mut t = 0.0;
    for k in 0..200_000usize {
        t = (k + 1) as f64 * DT;
        let fb = feedback(t, pos, table_z, [0.0, 0.3, 0.0]);
        step_demo(&mut c, &fb, wipe_demo(k, DT, table_z + 0.03), &mut out);
        pos = out.command.position;
        if c.phase() == Phase::Adapt && c.adapted_periods() >= 3 {
            break;
        }
    }
    assert_eq!(c.phase(), Phase::Adapt);
    (c, pos, t)
}

/// The point robot's reading on the table at `table_z`, with a live
/// sensor's ripple (1e-3 N).
fn feedback(t: f64, pos: [f64; 3], table_z: f64, vel: [f64; 3]) -> Feedback {
    let table = ElasticTable {
        ripple_n: 1e-3,
        ..ElasticTable::at(table_z)
    };
    table.feedback(t, pos, vel, 0.0)
}

/// One cycle at `t` with the table at z = 0.05 m (5 cm under
/// `adapting(0.1)`'s), the tool at `pos` sliding along y; returns the new
/// command.
fn step_over_dropped_table(
    c: &mut Controller,
    t: f64,
    pos: [f64; 3],
    out: &mut Output,
) -> [f64; 3] {
    c.step(
        &feedback(t, pos, 0.05, [0.0, 0.3, 0.0]),
        &Inputs::default(),
        out,
    );
    out.command.position
}

#[test]
fn nan_force_keeps_the_last_command_then_holds() {
    let (mut c, pos, mut t) = adapting(0.1);
    let mut out = Output::default();
    c.step(
        &feedback(t + DT, pos, 0.1, [0.0, 0.3, 0.0]),
        &Inputs::default(),
        &mut out,
    );
    let last = out.command.position;
    t += DT;
    let timeout = c.config().sensor_timeout_s;
    let mut held_at = None;
    for k in 1..200 {
        let mut fb = feedback(t + k as f64 * DT, pos, 0.1, [0.0, 0.3, 0.0]);
        fb.wrench[2] = f64::NAN;
        c.step(&fb, &Inputs::default(), &mut out);
        assert!(out.sensor_rejected);
        // The command never moves while the sensor is bad.
        assert_eq!(out.command.position, last, "cycle {k}");
        if c.phase() == Phase::Hold && held_at.is_none() {
            held_at = Some(k as f64 * DT);
        }
    }
    let held_at = held_at.expect("never held");
    assert!(
        held_at > timeout && held_at < timeout + 5.0 * DT,
        "held after {held_at} s, timeout {timeout} s"
    );
    assert_eq!(
        c.hold_reason(),
        Some("force sensor invalid or frozen longer than sensor_timeout_s")
    );
    // Hold is a safe stop: the command stays put even when the sensor recovers.
    for k in 0..100 {
        c.step(
            &feedback(t + 1.0 + k as f64 * DT, pos, 0.1, [0.0; 3]),
            &Inputs::default(),
            &mut out,
        );
        assert_eq!(out.command.position, last);
        assert_eq!(c.phase(), Phase::Hold);
    }
}

#[test]
fn a_frozen_force_reading_while_moving_holds() {
    let (mut c, pos, t) = adapting(0.1);
    let mut out = Output::default();
    let mut fb = feedback(t + DT, pos, 0.1, [0.0, 0.3, 0.0]);
    for k in 0..200 {
        fb.time = t + (k + 1) as f64 * DT; // time and motion go on, the reading does not
        c.step(&fb, &Inputs::default(), &mut out);
    }
    assert_eq!(c.phase(), Phase::Hold);
}

#[test]
fn a_force_above_the_limit_holds_and_backs_off() {
    let (mut c, pos, t) = adapting(0.1);
    let mut out = Output::default();
    let mut fb = feedback(t + DT, pos, 0.1, [0.0, 0.3, 0.0]);
    fb.wrench[2] = c.config().force_limit_n + 1.0;
    c.step(&fb, &Inputs::default(), &mut out);
    assert_eq!(c.phase(), Phase::Hold);
    assert_eq!(c.hold_reason(), Some("force above force_limit_n"));
    assert!(
        (out.command.position[2] - (pos[2] + 0.01)).abs() < 1e-12,
        "backs off 1 cm: {:?}",
        out.command.position
    );
    let t = out.transition.expect("the transition is reported");
    assert_eq!((t.from, t.to), (Phase::Adapt, Phase::Hold));
}

/// The laws go on learning while the contact is lost (a part of a tilted
/// stroke off the surface is adapted like the rest), but a surface lost for
/// good takes back what they learned without it: replayed while seeking,
/// the changed reference's dent (10 mm in 0.5 s) plunged the command at
/// several times the approach speed. The coached DOFs keep theirs.
#[test]
fn a_lost_surface_forgets_what_was_learned_without_it() {
    let (mut c, mut pos, t) = adapting(0.1);
    let mut out = Output::default();
    let n = c.dmp().n_kernels();
    let z = 2 * n..3 * n;
    // The weights as the contact left them: the table drops by 5 cm now.
    let before = c.dmp().weights().to_vec();
    let distance = |c: &Controller| -> f64 {
        c.dmp().weights()[z.clone()]
            .iter()
            .zip(&before[z.clone()])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let mut learned_meanwhile: f64 = 0.0;
    let mut sought = false;
    for k in 0..1000 {
        let tk = t + (k + 1) as f64 * DT;
        pos = step_over_dropped_table(&mut c, tk, pos, &mut out);
        if c.phase() == Phase::SeekContact {
            let moved = distance(&c);
            assert!(moved < 1e-9, "z weights {moved} from the loss's");
            sought = true;
            break;
        }
        learned_meanwhile = learned_meanwhile.max(distance(&c));
    }
    assert!(sought, "never went back to seeking: {:?}", c.phase());
    // The law did learn without the contact before the surface counted as lost.
    assert!(
        learned_meanwhile > 1e-3,
        "learned {learned_meanwhile} meanwhile"
    );
}

#[test]
fn a_lost_contact_sends_it_back_to_seeking_at_the_approach_speed() {
    let (mut c, mut pos, t) = adapting(0.1);
    let mut out = Output::default();
    // The table drops by 5 cm.
    let mut phases = vec![Phase::Adapt];
    let mut seek: Option<(f64, f64)> = None;
    let mut found: Option<(f64, f64)> = None;
    for k in 0..6000 {
        let tk = t + (k + 1) as f64 * DT;
        pos = step_over_dropped_table(&mut c, tk, pos, &mut out);
        if phases.last() != Some(&c.phase()) {
            phases.push(c.phase());
            match c.phase() {
                Phase::SeekContact => seek = Some((tk, pos[2])),
                Phase::Adapt if found.is_none() => found = Some((tk, pos[2])),
                _ => {}
            }
        }
    }
    // Over the seek phase the command descends at the approach speed.
    let ((t0, z0), (t1, z1)) = (
        seek.expect("never sought"),
        found.expect("never found the table again"),
    );
    let speed = (z0 - z1) / (t1 - t0);
    let v = c.config().adaptation.approach_speed;
    assert!(
        speed > 0.5 * v && speed <= 1.1 * v,
        "descended at {speed} m/s, approach speed {v} m/s"
    );
    assert_eq!(
        &phases[..],
        &[Phase::Adapt, Phase::SeekContact, Phase::Adapt],
        "{phases:?}"
    );
}
