"""The LWR-4 pressing its sponge on a 10 deg tilted table at 1 kHz: MuJoCo
(python/perimo/mjcf/kuka_lwr4.xml) against perimo's rapier World, steps per second.

The scene on both sides (crates/sim's, see benches/control.rs `Pressing`):
the arm starts at its home configuration (tool down, 5 cm above the wiping
centre (0.55, 0, 0.15)); its tool target slides +-4 cm along y at 0.5 Hz on
the tilted table's line, 6 mm into the table, so the sponge is pressed
(about 6 N) and slides with friction 0.5. 2 s of warm-up, untimed; then
PEERS_REPEATS (default 5) timed runs of STEPS steps each, median reported.

* MuJoCo: joint-space impedance (position actuators, gravity compensated)
  tracking joint targets precomputed (untimed) by damped least-squares IK
  on the MJCF for every millisecond of one 2 s period. Two ways to drive it:
  a Python loop (`d.ctrl[:] = q; mj_step`) and `mujoco.rollout` (the same
  steps and controls, the loop in C).
* perimo: crates/sim's Cartesian impedance law (2000 N/m, 150 N m/rad,
  damping ratio 0.9) in World.step_impedance, from a Python loop; the Rust
  loop's figure comes from `cargo bench --bench control -- 'sim step'`
  (table.py reads it from target/criterion).

Before timing, the MJCF's forward kinematics is checked against perimo's
(robots/kuka_lwr4.urdf) at 20 seeded configurations, and after timing both
sides report that they are in contact and the mean contact force.

Usage: python mujoco_lwr4.py OUT.json
       python mujoco_lwr4.py --interleave ROUNDS   (the loops in turn, ratios per round)
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

from common import CLOCK, median_seconds, row, write

HERE = os.path.dirname(os.path.abspath(__file__))
XML = os.path.join(HERE, "..", "..", "python", "perimo", "mjcf", "kuka_lwr4.xml")
RATE = 1000.0
DT = 1.0 / RATE
TILT = math.radians(10.0)
CENTRE = np.array([0.55, 0.0, 0.15])
HOME = np.array([0.0, 0.6913833701291453, 0.0, 1.592564071447348, 0.0, 0.8576452120133, 0.0])
PERIOD_STEPS = 2000  # the 0.5 Hz slide at 1 kHz
STEPS = int(os.environ.get("PEERS_SIM_STEPS", "5000"))
SEED = 20160101


def target(t: float) -> np.ndarray:
    y = CENTRE[1] + 0.04 * math.sin(2 * math.pi * 0.5 * t)
    z = CENTRE[2] + math.tan(TILT) * (y - CENTRE[1]) - 0.006
    return np.array([CENTRE[0], y, z])


def check_kinematics(m, d, kin) -> float:
    import mujoco

    rng = np.random.default_rng(SEED)
    lim = kin.joint_limits
    site = m.site("tool_tip").id
    err = 0.0
    for _ in range(20):
        q = rng.uniform(0.9 * lim[:, 0], 0.9 * lim[:, 1])
        d.qpos[:7] = q
        d.qpos[7] = 0.0
        mujoco.mj_kinematics(m, d)
        T = kin.forward_kinematics(q)
        err = max(err, float(np.abs(T[:3, 3] - d.site_xpos[site]).max()),
                  float(np.abs(T[:3, :3] - d.site_xmat[site].reshape(3, 3)).max()))
    return err


def ik_table(m, d) -> np.ndarray:
    """Joint targets for every step of one period: damped least squares on
    the tool_tip's position and orientation (kept pointing down as at home),
    warm-started along the path."""
    import mujoco

    site = m.site("tool_tip").id
    d.qpos[:] = 0.0
    d.qpos[:7] = HOME
    mujoco.mj_kinematics(m, d)
    r_des = d.site_xmat[site].reshape(3, 3).copy()
    q = HOME.copy()
    jp = np.zeros((3, m.nv))
    jr = np.zeros((3, m.nv))
    out = np.zeros((PERIOD_STEPS, 7))
    for k in range(PERIOD_STEPS):
        p_des = target(k * DT)
        for _ in range(20):
            d.qpos[:7] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            e_p = p_des - d.site_xpos[site]
            r = d.site_xmat[site].reshape(3, 3)
            e_r = 0.5 * (np.cross(r[:, 0], r_des[:, 0]) + np.cross(r[:, 1], r_des[:, 1])
                         + np.cross(r[:, 2], r_des[:, 2]))
            e = np.concatenate([e_p, e_r])
            if np.abs(e).max() < 1e-10:
                break
            mujoco.mj_jacSite(m, d, jp, jr, site)
            J = np.vstack([jp, jr])[:, :7]
            q = q + J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), e)
        out[k] = q
    return out


def mujoco_scene():
    """MuJoCo's model and data on the scene after the 2 s warm-up (untimed),
    the IK table of joint targets and the MJCF's largest forward-kinematics
    difference from the URDF's (checked)."""
    import mujoco

    import perimo

    m = mujoco.MjModel.from_xml_path(XML)
    d = mujoco.MjData(m)
    kin = perimo.Kinematics(perimo.robot_urdf_path("kuka_lwr4"), "base_link", "tool_tip")
    fk_err = check_kinematics(m, d, kin)
    assert fk_err < 1e-9, f"the MJCF's kinematics differ from the URDF's by {fk_err}"
    Q = ik_table(m, d)
    d.qpos[:] = 0.0
    d.qpos[:7] = HOME
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    for k in range(2 * PERIOD_STEPS):
        d.ctrl[:] = Q[k % PERIOD_STEPS]
        mujoco.mj_step(m, d)
    return m, d, Q, fk_err


def rollout_buffers(m):
    """`mujoco.rollout`'s state spec and its arrays for one STEPS-long rollout:
    initial state, controls, recorded states and sensors."""
    import mujoco

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    nstate = mujoco.mj_stateSize(m, spec)
    return (spec, np.zeros((1, nstate)), np.zeros((1, STEPS, m.nu)),
            np.zeros((1, STEPS, nstate)), np.zeros((1, STEPS, m.nsensordata)))


def bench_mujoco(rows: list) -> dict:
    import mujoco
    from mujoco import rollout

    m, d, Q, fk_err = mujoco_scene()
    clock = {"k": 2 * PERIOD_STEPS}

    def python_loop():
        kk = clock["k"]
        for i in range(STEPS):
            d.ctrl[:] = Q[(kk + i) % PERIOD_STEPS]
            mujoco.mj_step(m, d)
        clock["k"] = kk + STEPS

    t_py, _ = median_seconds(python_loop)
    rows.append(row("sim", f"MuJoCo {mujoco.__version__} (Python loop)", "steps/s, LWR-4 in contact",
                    STEPS / t_py, "steps/s", "d.ctrl = q; mj_step per step"))

    spec, init, ctrl, state_out, sens_out = rollout_buffers(m)

    def prepare():
        kk = clock["k"]
        ctrl[0] = Q[(kk + np.arange(STEPS)) % PERIOD_STEPS]
        mujoco.mj_getState(m, d, init[0], spec)

    def c_loop():
        rollout.rollout(m, d, init, ctrl, state=state_out, sensordata=sens_out)

    def advance():
        mujoco.mj_setState(m, d, state_out[0, -1], spec)
        mujoco.mj_forward(m, d)
        clock["k"] += STEPS

    times = []
    prepare()
    c_loop()
    advance()
    for _ in range(int(os.environ.get("PEERS_REPEATS", "5"))):
        prepare()
        t0 = CLOCK()
        c_loop()
        times.append(CLOCK() - t0)
        advance()
    t_c = float(np.median(times))
    rows.append(row("sim", f"MuJoCo {mujoco.__version__} (mujoco.rollout, C loop)",
                    "steps/s, LWR-4 in contact", STEPS / t_c, "steps/s",
                    "same controls, states recorded"))

    # In contact? Mean sponge spring force and the fraction of steps touching.
    table = m.geom("table").id
    sponge_q = m.jnt_qposadr[m.joint("sponge").id]
    touching, force = 0, 0.0
    kk = clock["k"]
    for i in range(PERIOD_STEPS):
        d.ctrl[:] = Q[(kk + i) % PERIOD_STEPS]
        mujoco.mj_step(m, d)
        touching += any(d.contact[j].geom1 == table or d.contact[j].geom2 == table
                        for j in range(d.ncon))
        force += 2000.0 * abs(d.qpos[sponge_q])
    return {"mujoco": mujoco.__version__, "fk_max_error": fk_err,
            "mujoco_contact_fraction": touching / PERIOD_STEPS,
            "mujoco_mean_sponge_force_n": force / PERIOD_STEPS,
            "mujoco_solver": "Newton (default), integrator implicitfast, dt 1 ms"}


def perimo_world():
    """perimo's World on the scene after the 2 s warm-up, with its tool's
    orientation, the impedance stiffness and one period of targets."""
    import perimo

    surface = perimo.Surface.tilted(float(CENTRE[2]), TILT, 0.0, (float(CENTRE[0]), float(CENTRE[1])))
    w = perimo.World("kuka_lwr4", surface, RATE)
    orientation = np.array(w.state.tool_orientation)
    stiffness = np.array([2000.0, 2000.0, 2000.0, 150.0, 150.0, 150.0])
    targets = np.array([target(k * DT) for k in range(PERIOD_STEPS)])
    for k in range(2 * PERIOD_STEPS):
        w.step_impedance(targets[k % PERIOD_STEPS], orientation, stiffness, 0.9)
    return w, orientation, stiffness, targets


def bench_perimo(rows: list) -> dict:
    w, orientation, stiffness, targets = perimo_world()
    clock = {"k": 2 * PERIOD_STEPS}

    def python_loop():
        kk = clock["k"]
        for i in range(STEPS):
            w.step_impedance(targets[(kk + i) % PERIOD_STEPS], orientation, stiffness, 0.9)
        clock["k"] = kk + STEPS

    t_py, _ = median_seconds(python_loop)
    rows.append(row("sim", "perimo World (rapier, Python loop)", "steps/s, LWR-4 in contact",
                    STEPS / t_py, "steps/s", "World.step_impedance per step"))
    touching, force = 0, 0.0
    for i in range(PERIOD_STEPS):
        w.step_impedance(targets[(clock["k"] + i) % PERIOD_STEPS], orientation, stiffness, 0.9)
        s = w.state
        touching += bool(s.in_contact)
        force += float(np.linalg.norm(s.wrench_base[:3]))
    return {"perimo_contact_fraction": touching / PERIOD_STEPS,
            "perimo_mean_force_n": force / PERIOD_STEPS}


def interleaved(rounds: int) -> None:
    """The four loops in turn, `rounds` times, so that the machine's speed
    (a shared VM's varies by tens of percent within minutes) is the same for
    every ratio: MuJoCo's `rollout` against `World.run_impedance` (both loops
    in native code, recording the states), and the two Python loops. Prints
    each round's steps/s and the median ratios."""
    import mujoco
    from mujoco import rollout

    m, d, Q, _ = mujoco_scene()
    spec, init, ctrl, state_out, sens_out = rollout_buffers(m)
    ctrl[0] = Q[np.arange(STEPS) % PERIOD_STEPS]

    w, orientation, stiffness, targets = perimo_world()
    rows = targets[np.arange(STEPS) % PERIOD_STEPS]

    def mj_c():
        mujoco.mj_getState(m, d, init[0], spec)
        t0 = CLOCK()
        rollout.rollout(m, d, init, ctrl, state=state_out, sensordata=sens_out)
        return CLOCK() - t0

    def mj_py():
        t0 = CLOCK()
        for i in range(STEPS):
            d.ctrl[:] = Q[i % PERIOD_STEPS]
            mujoco.mj_step(m, d)
        return CLOCK() - t0

    def pe_native():
        t0 = CLOCK()
        w.run_impedance(STEPS, rows, orientation, stiffness, 0.9)
        return CLOCK() - t0

    def pe_py():
        t0 = CLOCK()
        for i in range(STEPS):
            w.step_impedance(rows[i], orientation, stiffness, 0.9)
        return CLOCK() - t0

    loops = [("MuJoCo rollout", mj_c), ("perimo run_impedance", pe_native),
             ("MuJoCo Python loop", mj_py), ("perimo Python loop", pe_py)]
    for _, f in loops:
        f()  # one untimed pass each
    rates = {name: [] for name, _ in loops}
    for r in range(rounds):
        for name, f in loops:
            rates[name].append(STEPS / f())
        print(f"round {r + 1}: " + ", ".join(f"{n} {rates[n][-1]:,.0f}" for n, _ in loops))
    native = [a / b for a, b in zip(rates["perimo run_impedance"], rates["MuJoCo rollout"])]
    python = [a / b for a, b in zip(rates["perimo Python loop"], rates["MuJoCo Python loop"])]
    for n, _ in loops:
        print(f"{n}: median {np.median(rates[n]):,.0f} steps/s")
    print(f"perimo run_impedance / MuJoCo rollout, per round: median {np.median(native):.2f}, "
          f"range {min(native):.2f}-{max(native):.2f}")
    print(f"perimo Python loop / MuJoCo Python loop, per round: median {np.median(python):.2f}, "
          f"range {min(python):.2f}-{max(python):.2f}")


def main() -> None:
    if len(sys.argv) > 2 and sys.argv[1] == "--interleave":
        interleaved(int(sys.argv[2]))
        return
    out = sys.argv[1] if len(sys.argv) > 1 else "mujoco_lwr4.json"
    rows: list = []
    extra = bench_mujoco(rows)
    extra.update(bench_perimo(rows))
    for key, v in extra.items():
        print(f"  {key}: {v}", file=sys.stderr)
    write(out, rows, {"steps": STEPS, "rate_hz": RATE, "tilt_deg": 10.0, **extra})


if __name__ == "__main__":
    main()
