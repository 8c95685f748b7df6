"""The controller on two physics engines: `perimo run` against the built-in
rapier simulator (robot.driver = "simulator") and against MuJoCo
(`python -m perimo.mujoco_driver`, robot.driver = "external"), on the same
scenarios: the LWR-4 (and, with --robots, a Menagerie arm), flat and tilted
tables, the three adaptation methods.

Each run learns from the daemon's built-in demonstrator (0.8 Hz, +-8 cm,
3 cm above the wiping centre), reproduces, seeks contact and adapts; the
MuJoCo runs then get a coach's pushes (15 N along +x at 15-35 % of the
period for 4 periods, as `perimo wipe --coach force`, Fig. 9), applied by
the driver on the sponge. Reported per run, from summary.json and run.mcap:

- final: mean |F-F0|, RMS and contact of the 15th period from first contact
  (the last adaptation period of `perimo wipe`);
- periods to tolerance: the first period from which every period up to the
  15th has mean |F-F0| <= 0.5 N and contact >= 99 % (as metrics.json);
- with the pushes: the largest change of the commanded x over the period,
  inside the coached part (15-35 %, widened 5 % before and 10 % after, as
  `perimo wipe`) and outside it, between the period before the pushes and
  the last period of the run.

The built-in simulator runs free (`--free-run`: as fast as it computes); the
MuJoCo driver runs in real time, and so does `--engines sim-server` (the
same rapier simulator as a separate process behind the robot protocol: it
tells the protocol's latency and the machine's load from MuJoCo's physics).
Usage:

    python benches/mujoco_grid.py [--perimo target/release/perimo] [--out DIR]
        [--robots kuka-lwr4,menagerie:kuka_iiwa_14] [--surfaces flat,tilted:10]
        [--methods change-reference,direct,derived] [--engines builtin,sim-server,mujoco]

It writes DIR/grid.json and prints a Markdown table (benches/RESULTS.md).
Needs the perimo wheel (perimo._msgs), mujoco, iceoryx2 0.10 and mcap.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from typing import Any, Dict, List, Optional

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
PUSH = "15:+x:0.15-0.35:4:15"
PUSH_WINDOW = (0.15, 0.35)
FINAL_PERIOD = 14  # the 15th from first contact


def config_text(perimo: str, *, driver: str, surface: str, method: str, prefix: str,
                out_dir: str, timeout_ms: float) -> str:
    text = subprocess.run([perimo, "config", "--default"], check=True, capture_output=True,
                          text=True).stdout
    subs = {
        'driver = "simulator"': f'driver = "{driver}"',
        'surface = "tilted:10"': f'surface = "{surface}"',
        'source = "auto"': 'source = "simulator"',
        'prefix = "perimo"': f'prefix = "{prefix}"',
        'out_dir = "runs/daemon"': f'out_dir = "{out_dir}"',
        'save = "runs/daemon/skill.json"': f'save = "{out_dir}/skill.json"',
        'robot_timeout_ms = 50.0': f"robot_timeout_ms = {timeout_ms}",
        'method = "change-reference"': f'method = "{method}"',
    }
    if method == "derived":
        # Derived's own default gain (ControllerConfig::new(Derived): 2 x 0.288).
        subs["k_l = 0.3"] = "k_l = 0.576"
    for a, b in subs.items():
        if a not in text:
            raise SystemExit(f"the default configuration has no `{a}`")
        text = text.replace(a, b, 1)
    return text


def final_metrics(summary: Dict[str, Any]) -> Dict[str, Any]:
    periods = summary["force"]["periods"]
    adapt = [p for p in periods if p["phase"] == "adapt"]
    out: Dict[str, Any] = {"periods_in_contact": len(periods), "hold_reason": summary["hold_reason"]}
    if len(periods) <= FINAL_PERIOD:
        out["final"] = None
        return out
    f = periods[FINAL_PERIOD]
    out["final"] = {
        "force_mean_error_n": f["force_mean_error_n"],
        "force_rms_error_n": f["force_rms_error_n"],
        "contact_fraction": f["contact_fraction"],
    }
    ok = [p["force_mean_error_n"] <= 0.5 and p["contact_fraction"] >= 0.99
          for p in periods[: FINAL_PERIOD + 1]]
    tol = None
    for i in range(len(ok) - 1, -1, -1):
        if not ok[i]:
            break
        tol = i
    out["periods_to_force_tolerance"] = tol
    out["adapt_periods"] = len(adapt)
    return out


def motion_change(mcap_path: str, summary: Dict[str, Any]) -> Optional[Dict[str, float]]:
    """The commanded x by phase, the period before the first push against
    the run's last full period: the largest change inside and outside the
    coached part."""
    from mcap.reader import make_reader

    coach = [t for t in summary["transitions"] if t[2] == "coach"]
    if not coach:
        return None
    t_coach = coach[0][0]
    samples: Dict[int, List[float]] = {}
    with open(mcap_path, "rb") as fh:
        for _, ch, msg in make_reader(fh).iter_messages(topics=["/phase", "/tool/desired_pose"]):
            row = samples.setdefault(msg.log_time, [math.nan, math.nan, math.nan])
            d = json.loads(msg.data)
            if ch.topic == "/phase":
                row[0], row[1] = d["phi"], d["period_index"]
            else:
                row[2] = d["pose"]["position"]["x"]
    rows = sorted((t, r) for t, r in samples.items() if not any(math.isnan(v) for v in r))
    if not rows:
        return None
    t0 = rows[0][0]
    data = [((t - t0) / 1e9, r[0], int(r[1]), r[2]) for t, r in rows]
    # Log times are the controller's clock from the start: t_coach is in it.
    k_coach = next(k for (t, _, k, _) in data if t >= t_coach)
    k_last = data[-1][2] - 1
    n_bins = 50

    def cycle(k: int) -> List[float]:
        bins: List[List[float]] = [[] for _ in range(n_bins)]
        for (_, phi, kk, x) in data:
            if kk == k:
                bins[int(((phi / (2 * math.pi)) % 1.0) * n_bins) % n_bins].append(x)
        return [sum(b) / len(b) if b else math.nan for b in bins]

    before, after = cycle(k_coach - 1), cycle(k_last)
    lo, hi = PUSH_WINDOW[0] - 0.05, PUSH_WINDOW[1] + 0.1
    inside, outside = 0.0, 0.0
    for j in range(n_bins):
        if math.isnan(before[j]) or math.isnan(after[j]):
            continue
        d = abs(after[j] - before[j])
        if lo <= (j + 0.5) / n_bins < hi:
            inside = max(inside, d)
        else:
            outside = max(outside, d)
    return {"change_inside_m": inside, "change_outside_m": outside,
            "periods_before": k_coach - 1, "period_after": k_last}


def run_one(args: argparse.Namespace, engine: str, robot: str, surface: str, method: str,
            tag: str) -> Dict[str, Any]:
    out_dir = os.path.join(args.out, tag)
    shutil.rmtree(out_dir, ignore_errors=True)
    os.makedirs(out_dir)
    prefix = f"perimo/grid-{os.getpid()}-{tag}"
    driver_kind = "simulator" if engine == "builtin" else "external"
    cfg = os.path.join(out_dir, "perimo.toml")
    with open(cfg, "w") as f:
        f.write(config_text(args.perimo, driver=driver_kind, surface=surface, method=method,
                            prefix=prefix, out_dir=os.path.join(out_dir, "run"),
                            timeout_ms=args.timeout_ms))
    drv = None
    drv_summary = None
    if engine in ("mujoco", "sim-server"):
        if engine == "mujoco":
            cmd = [sys.executable, "-m", "perimo.mujoco_driver", "--robot", robot,
                   "--surface", surface, "--prefix", prefix]
            if args.push:
                cmd += ["--push", PUSH]
            ready = "perimo.mujoco_driver:"
        else:
            cmd = [args.perimo, "sim-server", "--robot", robot, "--surface", surface,
                   "--prefix", prefix]
            ready = "perimo sim-server:"
        drv_err = open(os.path.join(out_dir, "driver-stderr.txt"), "w")
        drv_out = open(os.path.join(out_dir, "driver-stdout.txt"), "w")
        drv = subprocess.Popen(cmd, stdout=drv_out, stderr=drv_err, stdin=subprocess.DEVNULL)
        end = time.time() + 60
        while time.time() < end:
            with open(drv_err.name) as f:
                if ready in f.read():
                    break
            if drv.poll() is not None:
                raise SystemExit(f"the driver exited: {open(drv_err.name).read()}")
            time.sleep(0.2)
    duration = args.duration_push if (engine == "mujoco" and args.push) else args.duration
    run_cmd = [args.perimo, "run", "--config", cfg, "--duration", str(duration), "--quiet"]
    if engine == "builtin":
        run_cmd.append("--free-run")
    t0 = time.time()
    with open(os.path.join(out_dir, "run-stdout.txt"), "w") as o, \
            open(os.path.join(out_dir, "run-stderr.txt"), "w") as e:
        rc = subprocess.run(run_cmd, stdout=o, stderr=e, stdin=subprocess.DEVNULL).returncode
    wall = time.time() - t0
    if drv is not None:
        drv.send_signal(signal.SIGTERM)
        try:
            drv.wait(20)
        except subprocess.TimeoutExpired:
            drv.kill()
            drv.wait()
        with open(os.path.join(out_dir, "driver-stdout.txt")) as f:
            text = f.read().strip()
        drv_summary = json.loads(text) if text else None
    with open(os.path.join(out_dir, "run", "summary.json")) as f:
        summary = json.load(f)
    row: Dict[str, Any] = {"engine": engine, "robot": robot, "surface": surface, "method": method,
                           "rc": rc, "wall_s": wall, "driver": drv_summary,
                           "deadline_misses": summary["deadline_misses"]}
    row.update(final_metrics(summary))
    if engine == "mujoco" and args.push:
        row["coaching"] = motion_change(os.path.join(out_dir, "run", "run.mcap"), summary)
    if not args.keep:
        for name in ("run.mcap",):
            p = os.path.join(out_dir, "run", name)
            if os.path.exists(p):
                os.remove(p)
    return row


def fmt(row: Dict[str, Any]) -> str:
    f = row.get("final")
    if not f:
        vals = ["-", "-", "-"]
    else:
        vals = [f"{f['force_mean_error_n']:.3f}", f"{f['force_rms_error_n']:.3f}",
                f"{100 * f['contact_fraction']:.1f}"]
    tol = row.get("periods_to_force_tolerance")
    c = row.get("coaching")
    coach = f"{1e3 * c['change_inside_m']:.1f} / {1e3 * c['change_outside_m']:.1f}" if c else "-"
    engine = {"builtin": "rapier (built-in)", "sim-server": "rapier (perimo sim-server)",
              "mujoco": "MuJoCo"}[row["engine"]]
    return (f"| {row['robot']} | {row['surface']} | {row['method']} | {engine} | "
            + " | ".join(vals) + f" | {'-' if tol is None else tol} | {coach} |")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--perimo", default=os.path.join(REPO, "target", "release", "perimo"))
    p.add_argument("--out", default=os.path.join(REPO, "target", "mujoco-grid"))
    p.add_argument("--robots", default="kuka-lwr4")
    p.add_argument("--surfaces", default="flat,tilted:10")
    p.add_argument("--methods", default="change-reference,direct,derived")
    p.add_argument("--engines", default="builtin,mujoco")
    p.add_argument("--duration", type=float, default=46.0, help="controller seconds of a run")
    p.add_argument("--duration-push", type=float, default=56.0,
                   help="controller seconds of a run with the pushes")
    p.add_argument("--no-push", dest="push", action="store_false")
    p.add_argument("--timeout-ms", type=float, default=200.0, help="transport.robot_timeout_ms")
    p.add_argument("--keep", action="store_true", help="keep every run.mcap")
    args = p.parse_args()
    if not os.access(args.perimo, os.X_OK):
        raise SystemExit(f"no perimo binary at {args.perimo} (cargo build --release, or --perimo)")
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for robot in args.robots.split(","):
        for surface in args.surfaces.split(","):
            for method in args.methods.split(","):
                for engine in args.engines.split(","):
                    if engine != "mujoco" and robot != "kuka-lwr4":
                        continue
                    tag = f"{engine}-{robot.replace(':', '_')}-{surface.replace(':', '_')}-{method}"
                    print(f"== {tag}", file=sys.stderr, flush=True)
                    row = run_one(args, engine, robot, surface, method, tag)
                    rows.append(row)
                    print(fmt(row), flush=True)
                    with open(os.path.join(args.out, "grid.json"), "w") as f:
                        json.dump(rows, f, indent=1)
    print()
    print("| arm | surface | method | engine | final mean \\|F-F0\\| N | RMS N | contact % "
          "| periods to tolerance | coaching: change inside / outside, mm |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print(fmt(row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
