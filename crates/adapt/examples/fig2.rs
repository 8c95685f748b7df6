//! The paper's Fig. 2: the three adaptation methods on a tilted surface in a
//! 1-DOF elastic environment. Prints the RMS error per period and writes
//! `fig2.csv` (or the path given as the first argument).

use perimo_adapt::Method;
use perimo_adapt::fig2::{Fig2Config, run_fig2};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "fig2.csv".into());
    let cfg = Fig2Config::default();
    let none = run_fig2(None, &cfg)?;
    let runs: Vec<_> = Method::ALL
        .iter()
        .map(|&m| run_fig2(Some(m), &cfg))
        .collect::<Result<_, _>>()?;
    println!(
        "Fig. 2: 1-DOF elastic environment (k_env = {} N/m), tilted surface (saw of ±{} mm), F_0 = {} N, {} Hz, {} Hz control",
        cfg.k_env,
        cfg.saw_amplitude * 1e3,
        cfg.force,
        cfg.frequency_hz,
        cfg.rate_hz
    );
    println!("RMS position error per period, mm (% of the saw's amplitude):");
    println!(
        "{:>6} {:>16} {:>16} {:>16} {:>16}",
        "period", "none", "change-ref", "direct", "derived"
    );
    let pct = |v: f64| format!("{:6.3} ({:5.1}%)", v * 1e3, 100.0 * v / cfg.saw_amplitude);
    for p in 0..cfg.periods {
        if p < 5 || p % 5 == 4 {
            println!(
                "{:>6} {:>16} {:>16} {:>16} {:>16}",
                p + 1,
                pct(none.position_rms[p]),
                pct(runs[0].position_rms[p]),
                pct(runs[1].position_rms[p]),
                pct(runs[2].position_rms[p])
            );
        }
    }
    let mut csv = String::from(
        "period,none_m,change_reference_m,direct_m,derived_m,none_n,change_reference_n,direct_n,derived_n\n",
    );
    for p in 0..cfg.periods {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{}\n",
            p + 1,
            none.position_rms[p],
            runs[0].position_rms[p],
            runs[1].position_rms[p],
            runs[2].position_rms[p],
            none.force_rms[p],
            runs[0].force_rms[p],
            runs[1].force_rms[p],
            runs[2].force_rms[p]
        ));
    }
    std::fs::write(&out, csv)?;
    println!("per-period errors written to {out}");
    Ok(())
}
