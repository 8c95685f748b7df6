"""A coached run's MCAP log, read with the PyPI ``mcap`` package as Foxglove
reads it: every ``foxglove.*`` message validates against the official JSON
schemas (vendored in ``third_party/foxglove-schemas/``), ``/tf`` has a
transform to every link of the URDF, the URDF is attached and on
``/robot_description``, the ``perimo`` metadata record identifies the run,
and the coach's pushes are on ``/coach``.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import perimo

mcap_reader = pytest.importorskip("mcap.reader")
jsonschema = pytest.importorskip("jsonschema")

REPO = Path(__file__).resolve().parents[2]
SCHEMAS = REPO / "third_party" / "foxglove-schemas"


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A short coached run (2 periods of adaptation, then the force coach),
    read once: schemas, messages per topic, attachments and metadata."""
    out = tmp_path_factory.mktemp("foxglove")
    r = perimo.run_wipe(periods=2, coach="force", surface="flat", out_dir=out)
    assert r.metrics["aborted"] is None, r.metrics["aborted"]
    with open(out / "run.mcap", "rb") as f:
        reader = mcap_reader.make_reader(f)
        schemas: dict[str, bytes] = {}
        schema_of: dict[str, str] = {}
        topics: dict[str, list[tuple[int, int, dict[str, Any]]]] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            assert channel.message_encoding == "json"
            assert schema is not None and schema.encoding == "jsonschema"
            schemas[schema.name] = schema.data
            schema_of[channel.topic] = schema.name
            topics.setdefault(channel.topic, []).append(
                (message.log_time, message.publish_time, json.loads(message.data))
            )
        attachments = {a.name: (a.media_type, a.data) for a in reader.iter_attachments()}
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return {
        "schemas": schemas,
        "schema_of": schema_of,
        "topics": topics,
        "attachments": attachments,
        "metadata": metadata,
    }


def _urdf_links(log: dict[str, Any]) -> tuple[str, list[str]]:
    (urdf_name,) = [n for n in log["attachments"] if n.endswith(".urdf")]
    media_type, data = log["attachments"][urdf_name]
    assert media_type == "application/xml"
    robot = ET.fromstring(data)
    assert robot.tag == "robot"
    return robot.get("name", ""), [link.get("name", "") for link in robot.iter("link")]


def test_every_foxglove_message_validates_against_the_official_schema(
    log: dict[str, Any],
) -> None:
    validators = {}
    for name, data in log["schemas"].items():
        if not name.startswith("foxglove."):
            continue
        vendored = (SCHEMAS / f"{name.removeprefix('foxglove.')}.json").read_bytes()
        # Embedded verbatim: the log's schema record is the vendored file.
        assert data == vendored, name
        schema = json.loads(vendored)
        cls = jsonschema.validators.validator_for(schema)
        cls.check_schema(schema)
        validators[name] = cls(schema)
    assert set(validators) == {
        "foxglove.FrameTransforms",
        "foxglove.JointStates",
        "foxglove.Log",
        "foxglove.PoseInFrame",
        "foxglove.SceneUpdate",
    }
    schema_of = log["schema_of"]
    assert schema_of["/joint_states"] == "foxglove.JointStates"
    assert schema_of["/tf"] == "foxglove.FrameTransforms"
    validated = 0
    for topic, messages in log["topics"].items():
        v = validators.get(schema_of[topic])
        if v is None:
            continue
        for _, _, m in messages:
            errors = list(v.iter_errors(m))
            assert not errors, f"{topic}: {errors[0].message} in {json.dumps(m)[:300]}"
            validated += 1
    assert validated > 1000, validated


def test_every_message_validates_against_the_schema_the_log_embeds(
    log: dict[str, Any],
) -> None:
    """perimo's own types (``perimo.*``) and ``/robot_description`` too."""
    validators = {}
    for name, data in log["schemas"].items():
        schema = json.loads(data)
        cls = jsonschema.validators.validator_for(schema)
        cls.check_schema(schema)
        validators[name] = cls(schema)
    checked = 0
    for topic, messages in log["topics"].items():
        v = validators[log["schema_of"][topic]]
        for _, _, m in messages:
            errors = list(v.iter_errors(m))
            assert not errors, f"{topic}: {errors[0].message}"
            checked += 1
    assert checked > 2000, checked


def _compose(transforms: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """World position of every child frame of one /tf message (parents
    listed before their children, as the URDF lists its joints)."""
    pose: dict[str, tuple[np.ndarray, np.ndarray]] = {"world": (np.zeros(3), np.eye(3))}
    for tf in transforms:
        t = tf["translation"]
        q = tf["rotation"]
        x, y, z, w = q["x"], q["y"], q["z"], q["w"]
        rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        p0, r0 = pose[tf["parent_frame_id"]]
        pose[tf["child_frame_id"]] = (p0 + r0 @ np.array([t["x"], t["y"], t["z"]]), r0 @ rot)
    return {k: v[0] for k, v in pose.items()}


def test_tf_has_a_moving_transform_to_every_urdf_link(log: dict[str, Any]) -> None:
    _, links = _urdf_links(log)
    assert len(links) == 12 and links[0] == "base_link" and "tool_tip" in links
    tf = log["topics"]["/tf"]
    assert len(tf) > 100
    positions: dict[str, list[np.ndarray]] = {link: [] for link in links}
    local_rotations: dict[str, list[tuple[float, ...]]] = {}
    for log_time, _, m in tf:
        children = [t["child_frame_id"] for t in m["transforms"]]
        assert sorted(children) == sorted(links), children
        assert len({(t["timestamp"]["sec"], t["timestamp"]["nsec"]) for t in m["transforms"]}) == 1
        world = _compose(m["transforms"])
        for link in links:
            positions[link].append(world[link])
        for t in m["transforms"]:
            r = t["rotation"]
            local_rotations.setdefault(t["child_frame_id"], []).append(
                (r["x"], r["y"], r["z"], r["w"])
            )
    for link in links:
        p = np.array(positions[link])
        if link == "base_link":
            np.testing.assert_allclose(p, 0.0, atol=1e-12)
            continue
        # No link at the origin, and every link above the base moves.
        assert np.all(np.linalg.norm(p, axis=1) > 1e-3), link
    for i in range(1, 8):
        # Each joint's transform turns during the run: none stale at identity.
        rots = np.array(local_rotations[f"link_{i}"])
        assert np.ptp(rots, axis=0).max() > 1e-3, f"link_{i} never turns"
    assert np.ptp(np.array(positions["tool_tip"]), axis=0).max() > 0.05


def test_tf_agrees_with_the_arm_drawn_on_scene(log: dict[str, Any]) -> None:
    tf_by_time = {t: m for t, _, m in log["topics"]["/tf"]}
    compared = 0
    for t, _, scene in log["topics"]["/scene"]:
        if t not in tf_by_time:
            continue
        world = _compose(tf_by_time[t]["transforms"])
        (arm,) = [e for e in scene["entities"] if e["id"] == "arm"]
        points = [np.array([p["x"], p["y"], p["z"]]) for p in arm["lines"][0]["points"]]
        frames = ["base_link"] + [f"link_{i}" for i in range(1, 8)] + ["tool_tip"]
        assert len(points) == len(frames)
        for frame, p in zip(frames, points):
            np.testing.assert_allclose(world[frame], p, atol=1e-9, err_msg=frame)
        compared += 1
    assert compared > 5, compared


def test_the_urdf_is_attached_and_on_robot_description(log: dict[str, Any]) -> None:
    name, _ = _urdf_links(log)
    assert name == "kuka_lwr4"
    (urdf_name,) = [n for n in log["attachments"] if n.endswith(".urdf")]
    desc = log["topics"]["/robot_description"]
    assert len(desc) == 1
    assert desc[0][2]["data"].encode() == log["attachments"][urdf_name][1]
    # Written at the start: no message before it.
    first = min(t for msgs in log["topics"].values() for t, _, _ in msgs)
    assert desc[0][0] == first
    # The run's configuration and the skill it saved.
    media, data = log["attachments"]["scenario.json"]
    assert media == "application/json"
    config = json.loads(data)
    assert config["robot"] == "kuka-lwr4" and config["coach"] == "force"
    media, data = log["attachments"]["skill.json"]
    assert media == "application/json" and "weights" in data.decode()


def test_the_metadata_record_identifies_the_run(log: dict[str, Any]) -> None:
    meta = log["metadata"]["perimo"]
    for key in (
        "robot",
        "surface",
        "method",
        "rate_hz",
        "force_target_n",
        "seed",
        "perimo_version",
        "wall_clock_start",
    ):
        assert key in meta, key
    assert meta["robot"] == "kuka-lwr4"
    assert meta["surface"] == "flat"
    assert meta["method"] == "change-reference"
    assert float(meta["rate_hz"]) == 500.0
    assert float(meta["force_target_n"]) == 6.0
    assert int(meta["seed"]) == 1
    assert meta["perimo_version"] == perimo.__version__
    start = datetime.fromisoformat(meta["wall_clock_start"].replace("Z", "+00:00"))
    assert start.tzinfo is not None and start.year >= 2024


def test_a_coached_run_logs_the_pushes_on_coach(log: dict[str, Any]) -> None:
    coach = log["topics"]["/coach"]
    assert len(coach) > 10
    assert {m["source"] for _, _, m in coach} == {"push"}
    peak = max(m["force"][0] for _, _, m in coach)
    assert 14.0 < peak < 16.0, peak


def test_log_and_publish_times_are_the_messages_timestamps(log: dict[str, Any]) -> None:
    for topic, messages in log["topics"].items():
        for log_time, publish_time, m in messages:
            assert log_time == publish_time, topic
            ts = m.get("timestamp")
            if ts is not None:
                assert ts["sec"] * 1_000_000_000 + ts["nsec"] == log_time, topic
