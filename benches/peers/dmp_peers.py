"""Periodic DMP, side by side: pydmps' DMPs_rhythmic, movement_primitives'
(discrete) DMP, and perimo's PeriodicDmp from Python.

Same work on every side: 6 DOFs, 50 kernels, dt = 0.002 s, one seeded
demonstration (a 6-DOF two-harmonic motion with noise, one period of 2*pi s,
that is Omega = 1 rad/s, as pydmps' rhythmic canonical system runs: 3141
samples). Timed, median over PEERS_REPEATS (default 5) repeats after one
untimed round, the setup (construction, learning before a step benchmark)
never inside the timing:

* learn: the time to learn the weights from the recorded demonstration
  (pydmps `imitate_path`, movement_primitives `imitate`, perimo
  `np.gradient` twice + `Ilwr.fit` with the phase known; and perimo
  `learn_offline`, which also has to find the frequency, on a 20 s
  recording of the same motion at 1 Hz);
* step: one `step()` call in a Python loop of STEPS calls, per call;
* rollout: perimo's batch `PeriodicDmp.rollout(dt, STEPS)` (one call, the
  loop in Rust), per step.

Each side's reproduction of the demonstration is checked (RMS error over one
period, in the JSON's notes) so that a fast wrong answer would show.

Usage: python dmp_peers.py OUT.json
"""

from __future__ import annotations

import math
import sys
import warnings

import numpy as np

from common import median_seconds, row, write

DOF, KERNELS, DT = 6, 50, 0.002
STEPS = 3000
SEED = 20160101


def demonstration() -> tuple[np.ndarray, np.ndarray]:
    """One period (2*pi s, Omega = 1 rad/s) of a seeded 6-DOF motion: phase
    (N,), positions (N, 6)."""
    rng = np.random.default_rng(SEED)
    n = int(2 * math.pi / DT)  # = pydmps' timesteps for a rhythmic DMP
    phase = 2 * math.pi * np.arange(n) / n
    a1 = rng.uniform(0.05, 0.2, DOF)
    a2 = rng.uniform(0.01, 0.05, DOF)
    p2 = rng.uniform(0, 2 * math.pi, DOF)
    centre = rng.uniform(-0.3, 0.3, DOF)
    y = (centre + a1 * np.sin(phase[:, None])
         + a2 * np.sin(2 * phase[:, None] + p2)
         + rng.normal(0, 1e-4, (n, DOF)))
    return phase, y


def rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def bench_pydmps(phase: np.ndarray, y: np.ndarray, rows: list) -> None:
    import pydmps

    def make():
        return pydmps.DMPs_rhythmic(n_dmps=DOF, n_bfs=KERNELS, dt=DT)

    holder = {}
    t_learn, _ = median_seconds(lambda: holder["d"].imitate_path(y_des=y.T.copy()),
                                setup=lambda: holder.update(d=make()))
    d = holder["d"]
    y_track, _, _ = d.rollout()
    err = rms(y_track[: len(y)], y)
    rows.append(row("dmp", "pydmps 0.2 DMPs_rhythmic", "learn (imitate_path)", t_learn * 1e3,
                    "ms", f"one period, {len(y)} samples; reproduction RMS {err:.2e}"))

    def steps():
        for _ in range(STEPS):
            d.step()

    t, _ = median_seconds(steps, setup=d.reset_state)
    rows.append(row("dmp", "pydmps 0.2 DMPs_rhythmic", "step (Python loop)", t / STEPS * 1e9,
                    "ns/step", "one Euler step per call"))
    t, _ = median_seconds(lambda: d.rollout(timesteps=STEPS))
    rows.append(row("dmp", "pydmps 0.2 DMPs_rhythmic", "rollout()", t / STEPS * 1e9,
                    "ns/step", "its rollout is the same Python loop"))


def bench_movement_primitives(phase: np.ndarray, y: np.ndarray, rows: list) -> None:
    from movement_primitives.dmp import DMP

    T = np.arange(len(y)) * DT
    exec_time = float(T[-1])

    def make():
        return DMP(n_dims=DOF, execution_time=exec_time, dt=DT, n_weights_per_dim=KERNELS)

    holder = {}
    t_learn, _ = median_seconds(lambda: holder["d"].imitate(T, y),
                                setup=lambda: holder.update(d=make()))
    d = holder["d"]
    d.configure(start_y=y[0], goal_y=y[-1])
    _, Y = d.open_loop()
    err = rms(Y[: len(y)], y[: len(Y)])
    rows.append(row("dmp", "movement_primitives 0.9.1 DMP", "learn (imitate)", t_learn * 1e3, "ms",
                    f"discrete DMP, same samples; reproduction RMS {err:.2e}"))
    n = min(STEPS, len(y) - 2)
    for fn in ("rk4-cython", "euler-cython"):
        state = {}

        def reset():
            d.reset()
            d.configure(start_y=y[0], goal_y=y[-1])
            state["y"], state["yd"] = y[0].copy(), np.zeros(DOF)

        def steps():
            yy, yd = state["y"], state["yd"]
            for _ in range(n):
                yy, yd = d.step(yy, yd, step_function=fn)

        t, _ = median_seconds(steps, setup=reset)
        note = "default integrator" if fn == "rk4-cython" else ""
        rows.append(row("dmp", "movement_primitives 0.9.1 DMP", f"step (Python loop, {fn})",
                        t / n * 1e9, "ns/step", note))


def bench_perimo(phase: np.ndarray, y: np.ndarray, rows: list) -> None:
    import perimo

    omega = 1.0

    def make():
        dmp = perimo.PeriodicDmp(DOF, KERNELS, omega)
        dmp.set_goal(0.5 * (y.min(axis=0) + y.max(axis=0)), immediate=True)
        return dmp, perimo.Ilwr.for_dmp(dmp, forgetting_factor=1.0)

    holder = {}

    def learn():
        dmp, ilwr = holder["d"]
        yd = np.gradient(y, DT, axis=0)
        ydd = np.gradient(yd, DT, axis=0)
        ilwr.fit(dmp, phase, y, yd, ydd)

    t_learn, _ = median_seconds(learn, setup=lambda: holder.update(d=make()))
    dmp, _ = holder["d"]
    yd0 = np.gradient(y, DT, axis=0)[0]
    dmp.set_state(y[0], yd0 / omega)
    dmp.phase = 0.0
    out = dmp.rollout(DT, len(y))
    err = rms(out[:-1], y[1:])
    rows.append(row("dmp", "perimo PeriodicDmp (Python)", "learn (gradient + Ilwr.fit)",
                    t_learn * 1e3, "ms",
                    f"one period, phase known; reproduction RMS {err:.2e}"))

    # learn_offline: frequency unknown, 20 s at 1 Hz (oscillator + regression).
    t20 = np.arange(int(20.0 / DT)) * DT
    ph20 = 2 * math.pi * 1.0 * t20
    idx = (np.round(ph20 / (2 * math.pi) * len(y)).astype(int)) % len(y)
    y20 = y[idx]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t_off, _ = median_seconds(lambda: perimo.learn_offline(t20, y20, KERNELS))
    rep = perimo.learn_offline(t20, y20, KERNELS)
    rows.append(row("dmp", "perimo PeriodicDmp (Python)", "learn_offline (frequency unknown)",
                    t_off * 1e3, "ms",
                    f"20 s at 1 Hz, {len(t20)} samples; found {rep.frequency_hz:.4f} Hz"))

    def steps():
        for _ in range(STEPS):
            dmp.step(DT)

    t, _ = median_seconds(steps)
    rows.append(row("dmp", "perimo PeriodicDmp (Python)", "step (Python loop)", t / STEPS * 1e9,
                    "ns/step", "one call into Rust per step"))
    t, _ = median_seconds(lambda: dmp.rollout(DT, STEPS))
    rows.append(row("dmp", "perimo PeriodicDmp (Python)", "rollout(dt, steps) batch",
                    t / STEPS * 1e9, "ns/step", "one call, the loop in Rust"))


def main() -> None:
    out = sys.argv[1] if len(sys.argv) > 1 else "dmp_peers.json"
    phase, y = demonstration()
    rows: list = []
    bench_pydmps(phase, y, rows)
    bench_movement_primitives(phase, y, rows)
    bench_perimo(phase, y, rows)
    import movement_primitives
    import perimo
    import pydmps  # noqa: F401
    versions = {"numpy": np.__version__, "pydmps": "0.2",
                "movement_primitives": getattr(movement_primitives, "__version__", "?"),
                "perimo": getattr(perimo, "__version__", "?")}
    write(out, rows, {"versions": versions, "dof": DOF, "kernels": KERNELS, "dt": DT,
                      "steps": STEPS, "seed": SEED})


if __name__ == "__main__":
    main()
