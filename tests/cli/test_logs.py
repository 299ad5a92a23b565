"""Logs of the `ballbot` CLI read with the official Python `mcap` package,
every message validated against its channel's JSON Schema."""

import json
import os
import subprocess
from pathlib import Path

import jsonschema
import pytest
from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("BALLBOT_BIN", ROOT / "target" / "debug" / "ballbot"))
FOXGLOVE = ROOT / "crates" / "ballbot-scenario" / "schemas" / "foxglove"


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "push.mcap"
    out = subprocess.run([BIN, "run", ROOT / "scenarios" / "push-recovery.toml", "-o", path],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    return path


@pytest.fixture(scope="module")
def cart_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "cart.mcap"
    out = subprocess.run([BIN, "run", ROOT / "scenarios" / "cart-arc.toml", "-o", path],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    return path


def validate_all(messages):
    """Validates every message against its channel's schema; counts by topic."""
    validators = {}
    counts = {}
    for topic, schema, message in messages:
        assert schema.encoding == "jsonschema"
        if schema.id not in validators:
            doc = json.loads(schema.data)
            validator = jsonschema.validators.validator_for(doc)
            validator.check_schema(doc)
            validators[schema.id] = validator(doc)
        validators[schema.id].validate(json.loads(message.data))
        counts[topic] = counts.get(topic, 0) + 1
    return counts


def read(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [(channel.topic, schema, message) for schema, channel, message in reader.iter_messages()]
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return summary, messages, metadata


def test_every_message_validates_against_its_schema(log):
    summary, messages, _ = read(log)
    assert {c.topic for c in summary.channels.values()} == {
        "/ballbot/state", "/ballbot/control", "/ballbot/events", "/tf", "/scene"}
    counts = validate_all(messages)
    assert counts["/ballbot/state"] >= 1200 and counts["/scene"] >= 360 and counts["/tf"] == 6 * counts["/scene"]


def test_foxglove_channels_use_the_published_schemas(log):
    _, messages, _ = read(log)
    used = {schema.name: json.loads(schema.data) for _, schema, _ in messages}
    for name in ("foxglove.FrameTransform", "foxglove.SceneUpdate"):
        assert used[name] == json.loads((FOXGLOVE / f"{name}.json").read_text())


def test_log_time_is_simulation_time(log):
    _, messages, metadata = read(log)
    for topic, _, message in messages:
        if topic in ("/ballbot/state", "/ballbot/control", "/ballbot/events"):
            assert message.log_time == round(json.loads(message.data)["t"] * 1e9)
            assert message.publish_time == message.log_time
    meta = metadata["scenario"]
    assert "push" in meta["scenario"] and json.loads(meta["parameters"])["body_mass"] == 10.0
    assert meta["ballbot_version"]


def test_the_scene_follows_the_robot(log):
    _, messages, _ = read(log)
    transforms = [json.loads(m.data) for topic, _, m in messages if topic == "/tf"]
    body = [t for t in transforms if t["child_frame_id"] == "body"]
    ball = [t for t in transforms if t["child_frame_id"] == "ball"]
    assert len(body) == len(ball) > 100
    # The ball's frame turns as it rolls; its centre stays at its radius.
    assert {t["translation"]["z"] for t in ball} == {0.25}
    assert len({round(t["rotation"]["w"], 6) for t in ball}) > 10
    for t in body:
        q = t["rotation"]
        assert abs(q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2 + q["w"] ** 2 - 1) < 1e-12


def test_cart_logs_validate_and_animate_the_cart(cart_log):
    summary, messages, metadata = read(cart_log)
    assert {c.topic for c in summary.channels.values()} == {
        "/cart/state", "/cart/control", "/cart/events", "/tf", "/scene"}
    counts = validate_all(messages)
    assert counts["/cart/state"] >= 400 and counts["/tf"] == 3 * counts["/scene"]
    states = [json.loads(m.data) for topic, _, m in messages if topic == "/cart/state"]
    assert max(abs(s["lateral_speed"]) for s in states) < 1e-9
    assert metadata["scenario"]["model"] == "cart"
