//! Issue 17: how the laws approach the surface. Direct and Derived go on
//! approaching into the contact until F_0 (slowing near it), and a part of
//! the period that has not touched the surface yet (a tilted table's
//! downhill end) is brought down to where the touched part says the
//! surface is, when the law knows the tool's position.

use perimo_adapt::{AdaptationConfig, ForceAdaptation, ForceSample, Method};
use perimo_dmp::{DmpConfig, Ilwr, IlwrConfig, PeriodicDmp};
use std::f64::consts::TAU;

const DT: f64 = 0.002;
const OMEGA: f64 = TAU * 0.5;
const STROKE: f64 = 0.08;

/// A DMP that wipes ±8 cm along y at z = 0.1 (0.5 Hz), learned by imitation.
fn wiping(method: Method) -> (PeriodicDmp, Ilwr, ForceAdaptation) {
    let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 30), OMEGA).unwrap();
    dmp.set_goal_immediate(&[0.5, 0.0, 0.1]).unwrap();
    dmp.set_state(&[0.5, 0.0, 0.1], &[0.0; 3]).unwrap();
    let mut ilwr = Ilwr::for_dmp(
        &dmp,
        IlwrConfig {
            forgetting_factor: 0.998,
            ..IlwrConfig::default()
        },
    )
    .unwrap();
    for _ in 0..10_000 {
        dmp.step(DT, &[]).unwrap();
        let p = dmp.phase();
        let y = [0.5, STROKE * p.sin(), 0.1];
        let yd = [0.0, STROKE * OMEGA * p.cos(), 0.0];
        let ydd = [0.0, -STROKE * OMEGA * OMEGA * p.sin(), 0.0];
        ilwr.update_imitation(&mut dmp, &y, &yd, &ydd).unwrap();
    }
    let law = ForceAdaptation::new(AdaptationConfig::new(3, method), 3).unwrap();
    (dmp, ilwr, law)
}

/// An elastic table (2 kN/m) through (y = 0, z = 0.1 + `height`) with a
/// slope `slope` along y: the force on a tool at `p`.
fn tilted(p: &[f64], height: f64, slope: f64) -> f64 {
    let surface = 0.1 + height + slope * p[1];
    (2000.0 * (surface - p[2])).max(0.0)
}

/// Runs `periods` periods (the tool at the command); per period the
/// fraction in contact and the largest force.
fn run(
    law: &mut ForceAdaptation,
    dmp: &mut PeriodicDmp,
    ilwr: &mut Ilwr,
    (height, slope): (f64, f64),
    with_position: bool,
    periods: usize,
) -> Vec<(f64, f64)> {
    let steps = (TAU / OMEGA / DT) as usize;
    let mut p = [dmp.y()[0], dmp.y()[1], dmp.y()[2]];
    let mut out = Vec::new();
    for _ in 0..periods {
        let (mut touching, mut peak) = (0usize, 0.0f64);
        for _ in 0..steps {
            let f = tilted(&p, height, slope);
            if with_position {
                law.set_measured_position(&p);
            }
            law.update(
                dmp,
                ilwr,
                &ForceSample {
                    measured: &[0.0, 0.0, f],
                    desired: &[0.0, 0.0, 6.0],
                },
                &[],
                DT,
            )
            .unwrap();
            p.copy_from_slice(&law.command()[..3]);
            touching += usize::from(f > 1.0);
            peak = peak.max(f);
        }
        out.push((touching as f64 / steps as f64, peak));
    }
    out
}

#[test]
fn direct_and_derived_approach_into_the_contact_until_f0() {
    for method in [Method::Direct, Method::Derived] {
        let (mut dmp, mut ilwr, mut law) = wiping(method);
        let first = run(&mut law, &mut dmp, &mut ilwr, (-0.004, 0.0), true, 3);
        // The flat table 4 mm below: found in the first period, and the
        // force reaches F_0 right away instead of being learned over
        // periods, without an overshoot.
        let (contact, peak) = first[1];
        assert!(contact > 0.99, "{method}: contact {contact}");
        assert!((5.5..=9.0).contains(&peak), "{method}: peak {peak} N");
    }
}

#[test]
fn the_untouched_part_of_a_tilted_stroke_comes_down_to_the_touched_surface() {
    // 15°, the centre 3 cm below the stroke (as the wipe scenario's
    // demonstration): the uphill end touches first, 8.6 mm down, the
    // downhill end is 5.1 cm above the table.
    let slope = 15f64.to_radians().tan();
    for method in Method::ALL {
        let full = |with_position: bool| {
            let (mut dmp, mut ilwr, mut law) = wiping(method);
            let r = run(
                &mut law,
                &mut dmp,
                &mut ilwr,
                (-0.03, slope),
                with_position,
                12,
            );
            let peak = r[1..].iter().map(|x| x.1).fold(0.0, f64::max);
            (r.iter().position(|x| x.0 > 0.99), peak, r)
        };
        let (with, peak, r) = full(true);
        let (without, peak0, r0) = full(false);
        eprintln!("{method}: with {with:?} {peak:.1} N, without {without:?} {peak0:.1} N");
        assert!(
            with.is_some_and(|k| k <= 4),
            "{method}: full contact from period {with:?}: {r:?}"
        );
        assert!(
            without.is_none_or(|k| k >= with.unwrap()),
            "{method}: without the position {without:?}, with it {with:?}: {r0:?}"
        );
        // This plant is harsher than an arm's (the tool is where it is
        // commanded, 2 kN/m, no impedance in series): the peak is bounded
        // relative to the law without the surface fit.
        assert!(
            peak <= 1.25 * peak0 + 1.0,
            "{method}: peak {peak} N ({peak0} N without): {r:?}"
        );
    }
}

#[test]
fn the_fitted_surface_gives_the_slope_of_the_table() {
    // The controller splits the force along this plane's normal to tell a
    // coach's push from the contact (README "Choices"): the slope of the
    // table touched, ẑ's (none) before the contact spans the plane.
    for (degrees, tol) in [(0.0f64, 0.02), (15.0, 0.05)] {
        let slope = degrees.to_radians().tan();
        let (mut dmp, mut ilwr, mut law) = wiping(Method::ChangeReference);
        assert_eq!(law.surface_slope(2), None, "before any contact");
        let r = run(&mut law, &mut dmp, &mut ilwr, (-0.004, slope), true, 8);
        let s = law
            .surface_slope(2)
            .unwrap_or_else(|| panic!("{degrees}°: no plane: {r:?}"));
        assert!(
            s[0].abs() < tol && (s[1] - slope).abs() < tol,
            "{degrees}°: slope {s:?}, the table's [0, {slope}]"
        );
        // Not a task-space position DOF, or not the fitted one.
        assert_eq!(law.surface_slope(3), None);
        law.seek_again();
        assert_eq!(law.surface_slope(2), None, "the surface lost");
    }
}

#[test]
fn a_noisy_reading_at_the_threshold_does_not_end_the_approach_into_the_contact() {
    // The flat table 4 mm below, read with ±0.4 N of sensor noise: as the
    // force rises through the 1 N threshold the reading dips back under it
    // for a cycle or two. Direct and Derived still press on to F_0 in the
    // first period instead of leaving the rest to the learning.
    for method in [Method::Direct, Method::Derived] {
        let (mut dmp, mut ilwr, mut law) = wiping(method);
        let steps = (TAU / OMEGA / DT) as usize;
        let mut p = [dmp.y()[0], dmp.y()[1], dmp.y()[2]];
        let mut second_period = Vec::new();
        for k in 0..3 * steps {
            let noise = 0.4 * (k as f64 * 2.1).sin();
            let f = tilted(&p, -0.004, 0.0);
            let read = if f > 0.0 {
                f + noise
            } else {
                noise.abs() * 0.1
            };
            law.set_measured_position(&p);
            law.update(
                &mut dmp,
                &mut ilwr,
                &ForceSample {
                    measured: &[0.0, 0.0, read],
                    desired: &[0.0, 0.0, 6.0],
                },
                &[],
                DT,
            )
            .unwrap();
            p.copy_from_slice(&law.command()[..3]);
            if (steps..2 * steps).contains(&k) {
                second_period.push(f);
            }
        }
        let mean = second_period.iter().sum::<f64>() / second_period.len() as f64;
        assert!(
            (5.0..=7.5).contains(&mean),
            "{method}: mean force {mean} N in period 1"
        );
    }
}

#[test]
fn a_part_higher_than_where_the_contact_was_found_is_relieved_in_the_first_periods() {
    // The table rises 5° towards −y, its top 4 mm under the stroke's centre:
    // the descending tool first touches it on its way uphill, and Direct
    // and Derived, whose laws act only on the next pass, would press the
    // rest of the way up with the plant's whole 2 kN/m. The first-contact
    // relief (k_p of (21) where the force is above F_0, over the first
    // period, fading over the second) takes 1 / (1 + K k_p) of the excess
    // back at once; once it has faded, the force is still held. This plant
    // has no lag (the tool is at the command, the force read at once), so
    // K k_p must stay under 1 here, or the relief alternates cycle by
    // cycle: 4e-4 m/N (the arms' sensor filter and dynamics carry the
    // controller's 8e-4 on ARMAR-III's 2 kN/m, as Changing the reference's).
    let slope = -5f64.to_radians().tan();
    let k_p = 4e-4;
    for method in [Method::Direct, Method::Derived] {
        let peaks = |k_p: f64| {
            let (mut dmp, mut ilwr, _) = wiping(method);
            let mut cfg = AdaptationConfig::new(3, method);
            cfg.k_p = vec![k_p; 3];
            let mut law = ForceAdaptation::new(cfg, 3).unwrap();
            run(&mut law, &mut dmp, &mut ilwr, (-0.004, slope), true, 10)
        };
        let raw = peaks(0.0);
        let relieved = peaks(k_p);
        let first = |r: &[(f64, f64)]| r[..2].iter().map(|x| x.1).fold(0.0, f64::max);
        let (raw_peak, peak) = (first(&raw), first(&relieved));
        eprintln!("{method}: first-period peak {peak:.2} N, {raw_peak:.2} N without the relief");
        assert!(
            raw_peak > 1.5 * 6.0,
            "{method}: the case presses {raw_peak} N only: {raw:?}"
        );
        let bound = 6.0 + 1.25 * (raw_peak - 6.0) / (1.0 + 2000.0 * k_p);
        assert!(
            peak <= bound,
            "{method}: peak {peak} N > {bound} N: {relieved:?}"
        );
        // After the relief: in contact throughout and no larger peak than
        // the law reaches without it.
        let late = |r: &[(f64, f64)]| r[3..].iter().map(|x| x.1).fold(0.0, f64::max);
        assert!(
            relieved[3..].iter().all(|x| x.0 > 0.99) && late(&relieved) <= late(&raw) + 0.5,
            "{method}: {relieved:?} (without the relief {raw:?})"
        );
    }
}
