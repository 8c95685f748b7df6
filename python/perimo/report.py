"""Figures of a ``perimo wipe`` run, in the style of the paper's.

Usage::

    python -m perimo.report RUN_DIR_OR_MCAP --out DIR [--runs RUN_DIR ...]

reads the run's MCAP log (``run.mcap``; a run directory also gives its
``metrics.json``) and writes PNG files into ``DIR``:

- ``force.png``: measured and desired contact force over time (Figs. 4, 5),
  with the controller's phases shaded;
- ``z_period.png``: the commanded height ``z_p`` over the period, one curve
  per period of contact, early periods light, late ones dark, with a colour
  bar giving the period (Fig. 5);
- ``xy_path.png``: the tool's x-y path in the period before coaching, while
  coached, and after (Fig. 8); without coaching, the first and the last
  period of contact; equal scales on both axes, so a circle looks round;
- ``frequency.png``: the DMP's frequency over time (the ``/phase`` topic; the
  oscillator's running estimate during the demonstration is not logged, so
  the curve holds the initial frequency until learning ends), and the
  demonstrator's true frequency (``demo_frequency_hz`` of the run's
  ``metrics.json``, when it is there) as a dashed reference line;
- ``fig2.png``: the per-period error of the three adaptation methods
  (Fig. 2): the force RMS error per period from the ``metrics.json`` of the
  runs given with ``--runs`` (one curve per run, labelled by its method), or,
  without ``--runs``, the position RMS error per period of the paper's 1-DOF
  experiment of section 5.1 (``perimo.run_fig2``) for each method.

Needs matplotlib: ``pip install perimo[plot]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np

import perimo

#: Figure size in inches; at ``--dpi`` 100 the PNGs are 800 x 450 pixels.
FIGSIZE = (8.0, 4.5)

#: The files ``make_report`` writes.
FIGURES = ("force.png", "z_period.png", "xy_path.png", "frequency.png", "fig2.png")

_PHASE_COLOURS = {
    "demonstrate": "#dddddd",
    "reproduce": "#e8f0ff",
    "seek-contact": "#fff0d0",
    "adapt": "#ffffff",
    "coach": "#ffe0e0",
    "hold": "#f0d0ff",
}


class MissingMatplotlib(RuntimeError):
    """matplotlib is not installed (``pip install perimo[plot]``)."""


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as e:
        raise MissingMatplotlib(
            "perimo.report needs matplotlib, which is not installed: "
            "pip install 'perimo[plot]' (or pip install matplotlib)"
        ) from e
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _mcap_path(path: Path) -> Path:
    return path / "run.mcap" if path.is_dir() else path


def _phase_spans(t: np.ndarray, names: np.ndarray) -> list[tuple[float, float, str]]:
    """(start, end, phase) of each stretch of one controller phase."""
    spans: list[tuple[float, float, str]] = []
    if len(t) == 0:
        return spans
    start = 0
    for k in range(1, len(t) + 1):
        if k == len(t) or names[k] != names[start]:
            end = t[k] if k < len(t) else t[-1]
            spans.append((float(t[start]), float(end), str(names[start])))
            start = k
    return spans


def _shade(ax: Any, spans: list[tuple[float, float, str]]) -> None:
    seen: set[str] = set()
    for a, b, name in spans:
        colour = _PHASE_COLOURS.get(name)
        if colour is None or colour == "#ffffff":
            continue
        label = None if name in seen else name.replace("_", " ")
        seen.add(name)
        ax.axvspan(a, b, color=colour, zorder=0, label=label)


def _periods(phi: np.ndarray) -> np.ndarray:
    """Period index of each sample, counted by the wraps of the phase."""
    wraps = np.concatenate([[0], (np.diff(phi) < -1.0).astype(int)])
    return np.cumsum(wraps)


def _fig_force(plt: Any, log: dict[str, dict[str, np.ndarray]], t0: float) -> Any:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    force = log["/force"]
    t = force["log_time"] - t0
    ax.plot(t, force["measured"][:, 2], lw=0.8, color="tab:blue", label="F (measured)")
    ax.plot(t, force["desired"][:, 2], lw=1.2, color="k", ls="--", label="F_d (reference)")
    if "/phase" in log:
        ph = log["/phase"]
        _shade(ax, _phase_spans(ph["log_time"] - t0, ph["controller_phase"]))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force z [N]")
    ax.set_title("Contact force and its reference (cf. Figs. 4, 5)")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _contact_mask(names: np.ndarray) -> np.ndarray:
    return np.isin(names, ["adapt", "coach"])


def _fig_z_period(plt: Any, log: dict[str, dict[str, np.ndarray]]) -> Any:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    ph = log["/phase"]
    pose = log["/tool/desired_pose"]
    z = np.interp(ph["log_time"], pose["log_time"], pose["pose.position"][:, 2])
    contact = _contact_mask(ph["controller_phase"])
    if contact.any():
        phi = ph["phi"][contact]
        zc = z[contact]
        idx = _periods(phi)
        n = int(idx.max()) + 1
        cmap = plt.get_cmap("viridis_r")
        norm = _normalize(0, max(n - 1, 1))
        for p in range(n):
            sel = idx == p
            if sel.sum() < 3:
                continue
            order = np.argsort(phi[sel])
            ax.plot(
                phi[sel][order],
                1e3 * zc[sel][order],
                color=cmap(norm(p)),
                lw=1.0,
            )
        mappable = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
        mappable.set_array(np.arange(n))
        bar = fig.colorbar(mappable, ax=ax, pad=0.02)
        bar.set_label("period of contact")
    else:
        ax.text(0.5, 0.5, "no contact in this run", transform=ax.transAxes, ha="center")
    ax.set_xlim(0.0, 2.0 * np.pi)
    ax.set_xlabel("phase φ [rad]")
    ax.set_ylabel("z_p [mm]")
    ax.set_title("Commanded height over the period, period by period (cf. Fig. 5)")
    ax.grid(alpha=0.3)
    return fig


def _fig_xy(plt: Any, log: dict[str, dict[str, np.ndarray]]) -> Any:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    ph = log["/phase"]
    pose = log["/tool/pose"]
    xy = np.column_stack(
        [np.interp(ph["log_time"], pose["log_time"], pose["pose.position"][:, i]) for i in (0, 1)]
    )
    names = ph["controller_phase"]
    idx = _periods(ph["phi"])
    coach = names == "coach"
    contact = _contact_mask(names)
    curves: list[tuple[np.ndarray, str, str]] = []
    if coach.any():
        first = int(np.argmax(coach))
        last = len(coach) - 1 - int(np.argmax(coach[::-1]))
        before = contact & (idx == idx[first] - 1)
        after_periods = idx[contact & (np.arange(len(idx)) > last)]
        curves.append((before, "before coaching", "tab:blue"))
        curves.append((coach, "while coached", "tab:red"))
        if len(after_periods):
            curves.append((contact & (idx == after_periods.max()), "after coaching", "tab:green"))
    elif contact.any():
        pc = idx[contact]
        curves.append((contact & (idx == pc.min()), "first period of contact", "tab:blue"))
        curves.append((contact & (idx == pc.max()), "last period of contact", "tab:green"))
    for mask, label, colour in curves:
        if mask.any():
            ax.plot(1e3 * xy[mask, 1], 1e3 * xy[mask, 0], color=colour, lw=1.2, label=label)
    if not curves:
        ax.text(0.5, 0.5, "no contact in this run", transform=ax.transAxes, ha="center")
    else:
        ax.legend(fontsize=8)
    ax.set_xlabel("y [mm]")
    ax.set_ylabel("x [mm]")
    # One millimetre is as long on both axes: the path's true shape.
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("Tool path before, during and after coaching (cf. Fig. 8)")
    ax.grid(alpha=0.3)
    return fig


def _normalize(vmin: float, vmax: float) -> Any:
    from matplotlib.colors import Normalize

    return Normalize(vmin=vmin, vmax=vmax)


def _fig_frequency(
    plt: Any,
    log: dict[str, dict[str, np.ndarray]],
    t0: float,
    demo_frequency_hz: Optional[float] = None,
) -> Any:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    ph = log["/phase"]
    t = ph["log_time"] - t0
    ax.plot(t, ph["omega"] / (2.0 * np.pi), color="tab:purple", lw=1.0, label="Ω / 2π of the DMP")
    if demo_frequency_hz is not None:
        ax.axhline(
            demo_frequency_hz,
            color="k",
            ls="--",
            lw=1.0,
            label=f"demonstrator's true frequency ({demo_frequency_hz:g} Hz)",
        )
    _shade(ax, _phase_spans(t, ph["controller_phase"]))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title("Frequency of the motion")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _fig2_from_runs(plt: Any, runs: Sequence[Path]) -> Any:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    for run in runs:
        path = run / "metrics.json" if run.is_dir() else run
        with open(path) as f:
            m = json.load(f)
        e = [p["force_rms_error_n"] for p in m["periods"]]
        ax.plot(range(len(e)), e, marker=".", label=f"{m['method']} ({path.parent.name})")
    ax.set_xlabel("period")
    ax.set_ylabel("RMS force error [N]")
    ax.set_title("Force error per period of the adaptation methods (cf. Fig. 2)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _fig2_experiment(plt: Any, periods: int) -> Any:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    for method in (None, "change-reference", "direct", "derived"):
        r = perimo.run_fig2(method, periods=periods)
        e = 1e3 * r["position_rms"]
        ax.plot(range(len(e)), e, marker=".", label=method or "no adaptation")
    ax.set_yscale("log")
    ax.set_xlabel("period")
    ax.set_ylabel("RMS position error [mm]")
    ax.set_title("1-DOF tilted surface: error per period of the three methods (Fig. 2)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return fig


def _demo_frequency_hz(log_path: Path) -> Optional[float]:
    """``demo_frequency_hz`` of the run's metrics.json (next to the log), if any."""
    metrics = (log_path if log_path.is_dir() else log_path.parent) / "metrics.json"
    try:
        with open(metrics) as f:
            value = json.load(f).get("demo_frequency_hz")
    except (OSError, ValueError, AttributeError):
        return None
    return float(value) if isinstance(value, (int, float)) else None


def _figure_makers(
    plt: Any,
    log_path: Path,
    runs: Optional[Sequence["str | Path"]],
    fig2_periods: int,
) -> dict[str, Callable[[], Any]]:
    log = perimo.read_log(_mcap_path(log_path))
    for topic in ("/force", "/phase", "/tool/pose", "/tool/desired_pose"):
        if topic not in log:
            raise perimo.FileError(f"{log_path}: the log has no {topic} topic")
    t0 = float(log["/phase"]["log_time"][0])
    demo_hz = _demo_frequency_hz(log_path)
    return {
        "force.png": lambda: _fig_force(plt, log, t0),
        "z_period.png": lambda: _fig_z_period(plt, log),
        "xy_path.png": lambda: _fig_xy(plt, log),
        "frequency.png": lambda: _fig_frequency(plt, log, t0, demo_hz),
        "fig2.png": lambda: (
            _fig2_from_runs(plt, [Path(r) for r in runs])
            if runs
            else _fig2_experiment(plt, fig2_periods)
        ),
    }


def make_figures(
    log_path: "str | Path",
    runs: Optional[Sequence["str | Path"]] = None,
    fig2_periods: int = 30,
) -> dict[str, Any]:
    """The matplotlib figures ``make_report`` saves, by file name, unsaved
    (the caller closes them)."""
    plt = _pyplot()
    makers = _figure_makers(plt, Path(log_path), runs, fig2_periods)
    return {name: make() for name, make in makers.items()}


def make_report(
    log_path: "str | Path",
    out_dir: "str | Path",
    runs: Optional[Sequence["str | Path"]] = None,
    dpi: int = 100,
    fig2_periods: int = 30,
) -> list[Path]:
    """Writes the figures of the run whose log is ``log_path`` (``run.mcap``
    or its directory) into ``out_dir``; returns the paths written.
    ``runs``: run directories (or metrics.json files) for ``fig2.png``."""
    plt = _pyplot()
    figures = _figure_makers(plt, Path(log_path), runs, fig2_periods)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, make in figures.items():
        fig = make()
        fig.tight_layout()
        path = out / name
        # No bbox_inches="tight": the PNG keeps FIGSIZE * dpi pixels.
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        written.append(path)
    return written


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line; returns the exit code."""
    ap = argparse.ArgumentParser(
        prog="python -m perimo.report",
        description="PNG figures of a perimo wipe run, in the style of Gams et al. 2016.",
    )
    ap.add_argument("log", type=Path, help="run directory (with run.mcap) or an .mcap file")
    ap.add_argument("--out", type=Path, required=True, help="directory for the PNG files")
    ap.add_argument(
        "--runs",
        type=Path,
        nargs="+",
        default=None,
        help="run directories whose metrics.json give fig2.png (default: the 1-DOF experiment)",
    )
    ap.add_argument("--dpi", type=int, default=100, help="dots per inch (100: 800 x 450 px)")
    ap.add_argument("--fig2-periods", type=int, default=30, help="periods of the 1-DOF experiment")
    a = ap.parse_args(argv)
    try:
        paths = make_report(a.log, a.out, a.runs, a.dpi, a.fig2_periods)
    except MissingMatplotlib as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (perimo.PerimoError, OSError, KeyError, json.JSONDecodeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    for p in paths:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
