//! The paper's Fig. 2 (§5.1): all three methods reduce the error on a tilted
//! surface; Changing the reference lags; Direct keeps a residual; Derived
//! cancels it (below 1 % of the saw's amplitude).

use perimo_adapt::Method;
use perimo_adapt::fig2::{Fig2Config, run_fig2};

/// Mean of the last `n` per-period RMS errors.
fn steady(v: &[f64], n: usize) -> f64 {
    v[v.len() - n..].iter().sum::<f64>() / n as f64
}

#[test]
fn the_three_methods_behave_as_in_fig2() {
    let cfg = Fig2Config::default();
    let a = cfg.saw_amplitude;
    let none = steady(&run_fig2(None, &cfg).unwrap().position_rms, 5);
    let chg = run_fig2(Some(Method::ChangeReference), &cfg).unwrap();
    let dir = run_fig2(Some(Method::Direct), &cfg).unwrap();
    let der = run_fig2(Some(Method::Derived), &cfg).unwrap();
    let (c, d, v) = (
        steady(&chg.position_rms, 5),
        steady(&dir.position_rms, 5),
        steady(&der.position_rms, 5),
    );
    println!(
        "steady-state RMS / amplitude: none {:.3}, change-ref {:.4}, direct {:.4}, derived {:.4}",
        none / a,
        c / a,
        d / a,
        v / a
    );
    // Without adaptation the error follows the saw: RMS of a triangle wave, a/√3.
    assert!(
        (none - a / 3f64.sqrt()).abs() < 0.01 * a,
        "no adaptation: {none}"
    );
    // Every method reduces the error well below that (at least 10×).
    for (name, e) in [("change-reference", c), ("direct", d), ("derived", v)] {
        assert!(e < none / 10.0, "{name}: {e} vs {none}");
    }
    // Changing the reference lags: the largest steady-state error of the three.
    assert!(c > d && c > v, "change-ref {c} direct {d} derived {v}");
    // Direct is better but keeps a residual error (its learning, low-passed
    // and given to the phase that caused the error, leaves 1.4× Derived's;
    // learned at the current phase it left 2.2×, and was unstable on the
    // simulated arms over long runs)...
    assert!(
        d > v * 1.2,
        "direct {d} should keep a residual above derived {v}"
    );
    assert!(d > 0.004 * a, "direct {d}");
    // ... and Derived cancels it.
    assert!(
        v < 0.01 * a,
        "derived steady-state RMS {:.3} % of the amplitude",
        100.0 * v / a
    );
    // And the force error follows: Derived's RMS force error is small.
    assert!(steady(&der.force_rms, 5) < 0.01 * a * cfg.k_env);
}

#[test]
fn the_methods_stay_stable_over_many_periods() {
    let cfg = Fig2Config {
        periods: 80,
        ..Fig2Config::default()
    };
    for m in Method::ALL {
        let run = run_fig2(Some(m), &cfg).unwrap();
        let mid = steady(&run.position_rms[..40], 10);
        let end = steady(&run.position_rms, 10);
        assert!(
            end < 1.3 * mid + 1e-5,
            "{m}: error grows from {mid} to {end}"
        );
    }
}

#[test]
fn derived_with_a_noisy_force_sensor() {
    // The Derived method differentiates the force error twice (through the
    // filter): with 0.2 N of sensor noise it still reduces the error well,
    // but the noise now sets its floor (Table 1's drawback).
    let clean = Fig2Config::default();
    let noisy = Fig2Config {
        force_noise_std: 0.2,
        ..Fig2Config::default()
    };
    let a = clean.saw_amplitude;
    let e_clean = steady(
        &run_fig2(Some(Method::Derived), &clean)
            .unwrap()
            .position_rms,
        5,
    );
    let e_noisy = steady(
        &run_fig2(Some(Method::Derived), &noisy)
            .unwrap()
            .position_rms,
        5,
    );
    let none = steady(&run_fig2(None, &noisy).unwrap().position_rms, 5);
    println!(
        "derived: clean {:.4} noisy {:.4} (of amplitude)",
        e_clean / a,
        e_noisy / a
    );
    assert!(e_noisy < none / 10.0);
    assert!(e_noisy > e_clean);
    assert!(e_noisy < 0.05 * a);
}
