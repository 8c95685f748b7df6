"""Prints the side-by-side table (markdown) from the JSON files of
dmp_peers.py and mujoco_lwr4.py and from criterion's estimates of the Rust
benchmarks (target/criterion/.../new/estimates.json, median), with the
ratios and the targets of issue 7.

The Rust side is given twice: criterion's median (batches of calls; on a
loaded machine it includes the time the benchmark was preempted) and the
median of the single calls that the harnesses' worst-case pass times
(`cargo bench` output, when given; robust to preemption, includes one
`Instant::now()` pair, ~20 ns).

Usage: python table.py DMP.json MUJOCO.json [CRITERION_DIR [CARGO_DMP.txt CARGO_CONTROL.txt]]
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any, Optional


def criterion_median_ns(root: str, group: str, bench: str) -> Optional[float]:
    """Median of a criterion benchmark, ns; None when it has not been run.
    Criterion keeps the group and bench names as directory names, with
    characters it does not allow in paths replaced by `_`."""
    def clean(s: str) -> str:
        return "".join(c if c.isalnum() or c in "-_." or ord(c) > 127 else "_" for c in s)

    for g in (group, clean(group)):
        for b in (bench, clean(bench)):
            p = os.path.join(root, g, b, "new", "estimates.json")
            if os.path.exists(p):
                with open(p) as f:
                    return float(json.load(f)["median"]["point_estimate"])
    return None


def single_call_median_ns(path: Optional[str], name: str) -> Optional[float]:
    """The median column of `name`'s line in a worst-case table (the first
    number after the name that is not the `calls` column of benches/control.rs)."""
    if not path or not os.path.exists(path):
        return None
    with open(path) as f:
        for line in f:
            if line.startswith(name + " ") and "time:" not in line:
                nums = line[len(name):].split()
                # dmp.rs: median p99 ...; control.rs: calls median p99 ...
                try:
                    return float(nums[1] if "control" in os.path.basename(path) else nums[0])
                except (IndexError, ValueError):
                    continue
    return None


def find(rows: list[dict[str, Any]], impl: str, what: str) -> Optional[float]:
    for r in rows:
        if r["impl"].startswith(impl) and r["what"].startswith(what):
            return float(r["value"])
    return None


def fmt_ns(v: Optional[float]) -> str:
    if v is None:
        return "n/a"
    return f"{v / 1000:.1f} µs" if v >= 1000 else f"{v:.0f} ns"


def verdict(ok: Optional[bool]) -> str:
    return "n/a" if ok is None else ("**met**" if ok else "**missed**")


def main() -> None:
    dmp_path, mj_path = sys.argv[1], sys.argv[2]
    crit = sys.argv[3] if len(sys.argv) > 3 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "..", "target", "criterion")
    with open(dmp_path) as f:
        dmp = json.load(f)
    with open(mj_path) as f:
        mj = json.load(f)

    rust_step = criterion_median_ns(crit, "dmp_step", "6dof_50kernels_omega1")
    rust_step_08 = criterion_median_ns(crit, "dmp_step", "6dof_50kernels")
    rust_sim = criterion_median_ns(crit, "sim step 1 kHz, in contact, 10° tilted table", "KukaLwr4")
    cargo_dmp = sys.argv[4] if len(sys.argv) > 4 else None
    cargo_control = sys.argv[5] if len(sys.argv) > 5 else None
    single_step = single_call_median_ns(cargo_dmp, "dmp_step/6dof_50kernels_omega1")
    single_step_08 = single_call_median_ns(cargo_dmp, "dmp_step/6dof_50kernels")
    single_sim = single_call_median_ns(cargo_control, "sim step 1 kHz tilted 10°/KukaLwr4")

    print(f"Load average while the Python side ran: dmp {tuple(round(x, 2) for x in dmp['load_average'])}, "
          f"sim {tuple(round(x, 2) for x in mj['load_average'])}; Python {dmp['python']}; "
          f"{dmp['versions']}; MuJoCo {mj.get('mujoco')}.")
    print()
    print("### Periodic DMP: 6 DOF, 50 kernels, dt = 0.002 s (median per step / per learning)")
    print()
    print("| implementation | operation | time | pydmps step ÷ this |")
    print("| --- | --- | ---: | ---: |")
    pyd = find(dmp["rows"], "pydmps", "step")
    for r in dmp["rows"]:
        v = r["value"]
        if r["unit"] == "ns/step":
            ratio = f"{pyd / v:.0f}×" if pyd else ""
            print(f"| {r['impl']} | {r['what']} | {fmt_ns(v)} | {ratio} |")
        else:
            print(f"| {r['impl']} | {r['what']} | {v:.2f} {r['unit']} | |")
    for name, v, note in [
        ("perimo PeriodicDmp (Rust, criterion)", rust_step, "step, Ω = 1 rad/s (1 sub-step, as pydmps)"),
        ("perimo PeriodicDmp (Rust, criterion)", rust_step_08, "step, 0.8 Hz (5 sub-steps)"),
        ("perimo PeriodicDmp (Rust, single calls)", single_step, "step, Ω = 1 rad/s"),
        ("perimo PeriodicDmp (Rust, single calls)", single_step_08, "step, 0.8 Hz"),
    ]:
        if v is None:
            continue
        ratio = f"{pyd / v:.0f}×" if (pyd and v) else ""
        print(f"| {name} | {note} | {fmt_ns(v)} | {ratio} |")
    print()
    pyd_learn = find(dmp["rows"], "pydmps", "learn")
    per_learn = find(dmp["rows"], "perimo", "learn (gradient")
    if pyd_learn and per_learn:
        print(f"Learning from the recorded demonstration: pydmps {pyd_learn:.1f} ms, perimo "
              f"{per_learn:.2f} ms ({pyd_learn / per_learn:.0f}× faster).")
        print()

    batch = find(dmp["rows"], "perimo", "rollout")
    print("### LWR-4 pressing a sponge on a 10° tilted table at 1 kHz (steps per second, median)")
    print()
    print("| implementation | steps/s | × real time |")
    print("| --- | ---: | ---: |")
    sims = [(r["impl"], r["value"]) for r in mj["rows"]]
    if rust_sim:
        sims.append(("perimo World (rapier, Rust loop, criterion)", 1e9 / rust_sim))
    if single_sim:
        sims.append(("perimo World (rapier, Rust loop, single calls)", 1e9 / single_sim))
    for name, sps in sims:
        print(f"| {name} | {sps:,.0f} | {sps / 1000:.1f}× |")
    print()
    mj_py = find(mj["rows"], "MuJoCo", "steps/s")
    mj_c = next((r["value"] for r in mj["rows"] if "rollout" in r["impl"]), None)
    per_py = find(mj["rows"], "perimo", "steps/s")
    if mj_c and rust_sim:
        single = f" ({1e9 / single_sim / mj_c:.2f} from single calls)" if single_sim else ""
        print(f"Ratio perimo (Rust) ÷ MuJoCo (C loop): {1e9 / rust_sim / mj_c:.2f} from criterion{single}; "
              f"perimo (Python loop) ÷ MuJoCo (Python loop): {per_py / mj_py:.2f}.")
    print(f"In contact: MuJoCo {100 * mj['mujoco_contact_fraction']:.1f} % of the steps "
          f"(mean sponge force {mj['mujoco_mean_sponge_force_n']:.1f} N), perimo "
          f"{100 * mj['perimo_contact_fraction']:.1f} % (mean |F| {mj['perimo_mean_force_n']:.1f} N).")
    print()
    print("### Targets")
    print()
    print("| target | measured | |")
    print("| --- | --- | --- |")
    for label, v in (("criterion", rust_step), ("single calls", single_step)):
        if pyd and v:
            print(f"| Rust step ≥ 500× faster than pydmps' step ({label}) | {pyd / v:.0f}× "
                  f"({fmt_ns(v)} vs {fmt_ns(pyd)}) | {verdict(pyd / v >= 500)} |")
    if pyd and batch:
        print(f"| Python batch rollout ≥ 100× faster than pydmps | {pyd / batch:.0f}× "
              f"({fmt_ns(batch)} vs {fmt_ns(pyd)} per step) | {verdict(pyd / batch >= 100)} |")
    for label, v in (("criterion", rust_sim), ("single calls", single_sim)):
        if v:
            x = 1e9 / v / 1000
            print(f"| perimo sim ≥ 20× real time at 1 kHz, LWR-4 in contact ({label}) | {x:.1f}× "
                  f"({fmt_ns(v)} per step) | {verdict(x >= 20)} |")


if __name__ == "__main__":
    main()
