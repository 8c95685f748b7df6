"""Learner, learn_offline, read_demonstration_csv and Skill (save/load,
JSON, dicts, pickling)."""

from __future__ import annotations

import copy
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

import perimo
from conftest import TAU


@pytest.fixture(scope="module")
def recording() -> tuple[np.ndarray, np.ndarray]:
    demo = perimo.Demonstrator(
        "circle", (0.55, 0.0, 0.15), (0.08, 0.1), 0.9, frequency_drift=0.01, seed=3
    )
    times, positions, freqs = demo.record(20.0)
    assert times.shape == (2400,) and positions.shape == (2400, 3) and freqs.shape == (2400,)
    return times, positions


def test_learn_offline_finds_the_frequency_and_reconstructs(recording) -> None:
    times, positions = recording
    rep = perimo.learn_offline(times, positions, 25)
    # The demonstrator drifts ±1 % around 0.9 Hz: within 2 %.
    assert abs(rep.frequency_hz - 0.9) / 0.9 < 0.02
    assert rep.converged_at_s < 15.0
    assert rep.drive_dof in (0, 1)
    assert rep.reconstruction_rms.shape == (3,)
    # 1 mm of mocap noise, 8-10 cm amplitude: reconstruction within 5 mm RMS.
    assert np.all(rep.reconstruction_rms < 0.005), rep.reconstruction_rms
    skill = rep.skill
    assert skill.dof == 3 and skill.n_kernels == 25
    assert skill.frequency_rad_s == pytest.approx(TAU * rep.frequency_hz)


def test_streaming_learner_equals_batch_learn(recording) -> None:
    times, positions = recording
    dt = float(times[1] - times[0])
    a = perimo.Learner(3, 20, drive=1, oscillator={"order": 8})
    b = perimo.Learner(3, 20, drive=1, oscillator={"order": 8})
    a.learn(positions, dt)
    for row in positions:
        b.update(row, dt)
    assert a.skill() == b.skill()
    assert a.ready and a.converged and a.drive_dof == 1
    assert a.config["oscillator"]["order"] == 8
    assert a.config["oscillator"]["coupling_strength"] == perimo.AdaptiveOscillator().config["coupling_strength"]
    y, yd, ydd = a.estimate()
    assert y.shape == yd.shape == ydd.shape == (3,)
    assert a.dmp().dof == 3


def test_learner_options_and_errors(recording) -> None:
    times, positions = recording
    rep = perimo.learn_offline(
        times, positions, 20, derivatives={"state_variable": {"cutoff_hz": 5.0}}, drive="largest_amplitude"
    )
    assert rep.skill.n_kernels == 20
    with pytest.raises(perimo.InvalidParameterError, match="drive"):
        perimo.Learner(3, 20, drive=3)
    with pytest.raises(perimo.InvalidParameterError, match="unknown field"):
        perimo.Learner(3, 20, oscilator={})
    with pytest.raises(perimo.ShapeError, match="positions"):
        perimo.learn_offline(times, positions[:-1], 20)
    # Too short to find the frequency: the arguments are fine, the learning
    # did not converge.
    with pytest.raises(perimo.ConvergenceError, match="did not converge"):
        perimo.learn_offline(times[:100], positions[:100], 20)
    with pytest.raises(perimo.InvalidParameterError, match="increas"):
        perimo.learn_offline(times[::-1].copy(), positions, 20)


def test_read_demonstration_csv(tmp_path: Path) -> None:
    path = tmp_path / "demo.csv"
    t = np.arange(0.0, 1.0, 0.01)
    rows = ["t,x,y"] + [f"{ti},{np.sin(ti)},{np.cos(ti)}" for ti in t]
    path.write_text("\n".join(rows) + "\n")
    times, positions, labels = perimo.read_demonstration_csv(path)
    assert times.shape == (100,) and positions.shape == (100, 2) and labels == ["x", "y"]
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,1\n0.1,oops\n")
    with pytest.raises(perimo.FileError) as info:
        perimo.read_demonstration_csv(bad)
    assert info.value.path == str(bad)


def learned_skill() -> perimo.Skill:
    dmp = perimo.PeriodicDmp(2, 12, 5.0)
    dmp.weights = np.random.default_rng(1).normal(size=(2, 12))
    dmp.set_goal([0.3, -0.2], immediate=True)
    for _ in range(123):
        dmp.step(0.002)
    skill = dmp.to_skill()
    skill.labels = ["x", "y"]
    return skill


def test_skill_save_load_round_trip(tmp_path: Path) -> None:
    skill = learned_skill()
    path = tmp_path / "wipe.skill.json"
    skill.save(path)
    loaded = perimo.Skill.load(str(path))
    assert loaded == skill
    assert loaded.labels == ["x", "y"]
    assert np.array_equal(loaded.weights, skill.weights)
    assert loaded.to_json() == skill.to_json()
    # The file is the documented JSON format.
    data = json.loads(path.read_text())
    assert data["format"] == perimo.SKILL_FORMAT and data["version"] == perimo.SKILL_VERSION


def test_skill_dict_json_pickle_copy_round_trips() -> None:
    skill = learned_skill()
    d = skill.to_dict()
    assert set(d) >= {"format", "version", "dmp", "frequency", "goal", "weights", "start_y"}
    assert perimo.Skill.from_dict(d) == skill
    assert perimo.Skill.from_json(skill.to_json()) == skill
    assert pickle.loads(pickle.dumps(skill)) == skill
    assert copy.copy(skill) == skill and copy.deepcopy(skill) == skill
    # numpy values in a dict are fine too.
    d["goal"] = np.array(d["goal"])
    assert perimo.Skill.from_dict(d) == skill


def test_skill_replays_the_dmp_it_came_from() -> None:
    dmp = perimo.PeriodicDmp(2, 12, 5.0)
    dmp.weights = np.random.default_rng(2).normal(size=(2, 12))
    for _ in range(50):
        dmp.step(0.002)
    replay = perimo.Skill.from_dmp(dmp).to_dmp()
    assert np.array_equal(replay.rollout(0.002, 500), dmp.rollout(0.002, 500))
    assert replay.frequency_rad_s == dmp.frequency_rad_s and replay.phase == dmp.phase


def test_bad_skill_files_raise_file_error_with_the_path(tmp_path: Path) -> None:
    missing = tmp_path / "missing.json"
    with pytest.raises(perimo.FileError, match="No such file") as info:
        perimo.Skill.load(missing)
    assert info.value.path == str(missing)

    skill_text = learned_skill().to_json()
    cases = {
        "not json": "{",
        "other version": skill_text.replace('"version": 1', '"version": 99'),
        "unknown field": skill_text.replace('"format"', '"extra": 1, "format"', 1),
        "wrong size": json.dumps({**json.loads(skill_text), "goal": [0.0]}),
    }
    for name, text in cases.items():
        p = tmp_path / f"{name}.json"
        p.write_text(text)
        with pytest.raises(perimo.FileError) as info:
            perimo.Skill.load(p)
        assert info.value.path == str(p), name
    with pytest.raises(perimo.FileError, match="version 99"):
        perimo.Skill.from_json(cases["other version"])
    with pytest.raises(perimo.FileError):
        perimo.Skill.from_dict({"format": "perimo-skill"})
    with pytest.raises(perimo.ShapeError):
        learned_skill().labels = ["only one"]


@pytest.mark.parametrize("seed", [3, 8])
def test_a_figure_eight_wide_across_is_learned_at_the_persons_frequency(seed: int) -> None:
    # The wide side (x, 0.1 m) goes back and forth twice a period, the
    # narrow one (y) once: y carries the period and drives the oscillator,
    # offline and streaming. (Driven by x, 1.6 Hz was learned.)
    demo = perimo.Demonstrator("figure_eight", amplitude=(0.1, 0.03), frequency_hz=0.8, seed=seed)
    times, positions, freqs = demo.record(20.0)
    rep = perimo.learn_offline(times, positions)
    assert rep.drive_dof == 1
    assert abs(rep.frequency_hz - freqs[-1]) / freqs[-1] < 0.02
    assert rep.reconstruction_rms[0] < 0.1 * 0.1 and rep.reconstruction_rms[1] < 0.1 * 0.03
    learner = perimo.Learner(3, 50)
    for k in range(1, len(times)):
        learner.update(positions[k], times[k] - times[k - 1])
    assert learner.drive_dof == 1
    assert abs(learner.frequency_hz - freqs[-1]) / freqs[-1] < 0.02
