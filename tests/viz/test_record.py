"""`mjx-atron record`: MCAP files read back with the mcap package, checked against the physics."""

import json
import struct
from pathlib import Path

import mujoco
import numpy as np
import pytest
from cli_helpers import assert_usage_error, cli, cli_inline
from mcap.reader import make_reader

from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot
from mjx_atron.sim.native import NativeSim
from mjx_atron.study.results import load_run

TOPICS = {
    "/robot": ("foxglove.SceneUpdate", "protobuf", "protobuf"),
    "/tf": ("foxglove.FrameTransforms", "protobuf", "protobuf"),
    "/floor": ("foxglove.SceneUpdate", "protobuf", "protobuf"),
    "/com_path": ("foxglove.SceneUpdate", "protobuf", "protobuf"),
    "/reward": ("mjx_atron.PeriodReward", "jsonschema", "json"),
    "/modules": ("mjx_atron.ModulesPeriod", "jsonschema", "json"),
}


# -- a minimal protobuf wire-format reader (the foxglove messages are protobuf) ---------------


def fields(buf: bytes) -> dict[int, list]:
    """Field number -> values: ints (varint), floats (fixed64 as double), bytes (length)."""
    out: dict[int, list] = {}
    i = 0

    def varint():
        nonlocal i
        v = shift = 0
        while True:
            b = buf[i]
            i += 1
            v |= (b & 0x7F) << shift
            shift += 7
            if b < 0x80:
                return v

    while i < len(buf):
        key = varint()
        num, wire = key >> 3, key & 7
        if wire == 0:
            val = varint()
        elif wire == 1:
            (val,) = struct.unpack_from("<d", buf, i)
            i += 8
        elif wire == 2:
            n = varint()
            val = buf[i : i + n]
            i += n
        elif wire == 5:
            (val,) = struct.unpack_from("<f", buf, i)
            i += 4
        else:
            raise ValueError(f"wire type {wire}")
        out.setdefault(num, []).append(val)
    return out


def doubles(buf: bytes, n: int) -> list[float]:
    f = fields(buf)
    return [f.get(k, [0.0])[0] for k in range(1, n + 1)]


def frame_transforms(data: bytes) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Child frame -> (translation xyz, rotation wxyz) of a foxglove.FrameTransforms."""
    out = {}
    for t in fields(data)[1]:
        f = fields(t)
        child = f[3][0].decode()
        x, y, z = doubles(f[4][0], 3)
        qx, qy, qz, qw = doubles(f[5][0], 4)
        assert f[2][0] == b"world"
        out[child] = (np.array([x, y, z]), np.array([qw, qx, qy, qz]))
    return out


def read(path: Path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [
            (ch.topic, m.log_time, m.publish_time, m.data) for _, ch, m in reader.iter_messages()
        ]
        schemas = {
            ch.topic: (summary.schemas[ch.schema_id], ch.message_encoding)
            for ch in summary.channels.values()
        }
        metadata = {r.name: r.metadata for r in reader.iter_metadata()}
    return schemas, messages, metadata


def by_topic(messages, topic):
    return [(t, data) for top, t, _, data in messages if top == topic]


def simulate_qpos(robot, config, action, n_periods):
    """The qpos after every step since t = 0 (index = step), from a fresh NativeSim."""
    sim = NativeSim(robot, config)
    trace = [sim.data.qpos.copy()]
    sim.run(np.zeros(robot.n_modules, int), config.settle_steps(robot), trace)
    coms = [sim.data.subtree_com[0].copy()]
    for _ in range(n_periods):
        sim.run(np.asarray(action), config.period_steps(robot), trace)
        coms.append(sim.data.subtree_com[0].copy())
    return np.asarray(trace), np.asarray(coms)


@pytest.fixture(scope="module")
def controller_mcap(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "srl.mcap"
    r = cli(
        "record", "--robot", "two-wheeler", "--controller", "SRL", "--physics", "ussr2008",
        "--period", "1.5", "--minutes", "0.05", "--fps", "25", "--out", out, "--quiet",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    return out


def test_record_has_the_foxglove_channels_and_counts(controller_mcap):
    schemas, messages, metadata = read(controller_mcap)
    assert {t: (s.name, s.encoding, enc) for t, (s, enc) in schemas.items()} == TOPICS
    for topic in ("/reward", "/modules"):
        assert json.loads(schemas[topic][0].data)["type"] == "object"
    # 3 s of periods (2 x 1.5 s) after the 2 s settle phase, at 25 fps: 5 * 25 + 1 frames
    tf = by_topic(messages, "/tf")
    assert len(tf) == 126
    assert len(by_topic(messages, "/reward")) == 2
    assert len(by_topic(messages, "/modules")) == 2
    assert len(by_topic(messages, "/com_path")) == 2
    assert len(by_topic(messages, "/robot")) == 1
    assert all(log == pub for _, log, pub, _ in messages)
    times = np.array([t for t, _ in tf])
    assert times[0] == 0 and times[-1] == 5_000_000_000
    gaps = np.diff(times)
    assert (gaps > 0).all()
    # frames sit on 10 ms physics steps, within half a step of 40 ms apart
    assert (times % 10_000_000 == 0).all()
    assert np.abs(times - np.arange(len(times)) * 40_000_000).max() <= 5_000_000
    rewards = [json.loads(d) for _, d in by_topic(messages, "/reward")]
    assert [t for t, _ in by_topic(messages, "/reward")] == [3_500_000_000, 5_000_000_000]
    assert [r["period"] for r in rewards] == [0, 1]
    meta = metadata["mjx_atron"]
    assert meta["robot"] == "two-wheeler" and meta["physics"] == "ussr2008"
    assert json.loads(meta["morphology"])["name"] == "two-wheeler"
    # the scene: six hemisphere meshes, each locked to its own frame of /tf, wound outward
    ((_, scene),) = by_topic(messages, "/robot")
    entities = [fields(e) for e in fields(scene)[2]]
    frames = [e[2][0].decode() for e in entities]
    assert set(frames) == set(frame_transforms(tf[0][1])) - {"com"}
    assert len(frames) == 6 and [e[3][0].decode() for e in entities] == frames
    colours = set()
    for e in entities:
        assert e[5] == [1]  # frame_locked
        (tri,) = e[12]  # triangles
        t = fields(tri)
        points = np.array([doubles(p, 3) for p in t[2]])
        indices = np.frombuffer(t[5][0], "<u4").reshape(-1, 3)  # packed fixed32
        assert len(points) == 49 and len(indices) == 94 and indices.max() == 48
        a, b, c = (points[indices[:, k]] for k in range(3))
        outward = np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c - 3 * points.mean(0))
        assert (outward > 0).all()
        colours.add(tuple(np.round(doubles(t[3][0], 4), 2)))
    assert colours == {(0.16, 0.42, 0.85, 1.0), (0.9, 0.32, 0.2, 1.0)}


def test_record_poses_and_rewards_match_the_simulation(controller_mcap):
    robot = build_robot(get_robot("two-wheeler"), "ussr2008")
    config = TrialConfig(period_s=1.5)
    qpos, coms = simulate_qpos(robot, config, [0, 1, 2], 2)
    _, messages, _ = read(controller_mcap)
    tf = by_topic(messages, "/tf")
    model = robot.mj_model
    data = mujoco.MjData(model)
    names = [
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g)) for g in robot.hemisphere_geoms
    ]
    for k in (0, 60, 87, len(tf) - 1):
        t, payload = tf[k]
        step = t // 10_000_000
        data.qpos[:] = qpos[step]
        mujoco.mj_forward(model, data)
        got = frame_transforms(payload)
        for name, g in zip(names, robot.hemisphere_geoms, strict=True):
            pos, quat = got[name]
            np.testing.assert_allclose(pos, data.geom_xpos[g], atol=1e-12)
            mat = np.zeros(9)
            mujoco.mju_quat2Mat(mat, quat)
            np.testing.assert_allclose(mat, data.geom_xmat[g], atol=1e-9)
        np.testing.assert_allclose(got["com"][0], data.subtree_com[0], atol=1e-12)
    assert np.linalg.norm(qpos[-1][:2] - qpos[0][:2]) > 0.01  # the robot did move
    rewards = [json.loads(d) for _, d in by_topic(messages, "/reward")]
    expect = np.linalg.norm(np.diff(coms, axis=0), axis=1)
    np.testing.assert_allclose([r["reward"] for r in rewards], expect, rtol=1e-12)
    np.testing.assert_allclose([r["velocity"] for r in rewards], expect / 1.5, rtol=1e-12)
    assert [r["sim_reward"] for r in rewards] == [r["reward"] for r in rewards]
    modules = [json.loads(d) for _, d in by_topic(messages, "/modules")]
    assert [m["name"] for m in modules[0]["modules"]] == ["axle", "wheel1", "wheel2"]
    assert [m["action_name"] for m in modules[1]["modules"]] == [
        "HomeStop",
        "RightRotate",
        "LeftRotate",
    ]
    assert modules[0]["modules"][0]["q"] is None


@pytest.mark.slow
def test_replay_of_a_run_trial_publishes_the_recorded_numbers(tmp_path, ussr2008_run_program):
    run_dir = tmp_path / "run"
    # the program of test_cli's run and test_reliability's ussr2008 groups (1 s periods, chunks
    # of 3, 8 lanes; the strategy, seed and trial count are arguments): often cached
    r = cli(
        "run", "--robot", "two-wheeler", "--trials", "2", "--minutes", "0.12", "--period", "1",
        "--chunk", "3", "--physics", "ussr2008", "--out", run_dir, "--quiet",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    run = load_run(run_dir)
    out = tmp_path / "replay.mcap"
    r = cli_inline("record", "--run", run_dir, "--trial", 1, "--fps", 10, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    _, messages, metadata = read(out)
    rewards = [json.loads(d) for _, d in by_topic(messages, "/reward")]
    modules = [json.loads(d) for _, d in by_topic(messages, "/modules")]
    n = run.reward.shape[1]
    assert n == 7 and len(rewards) == n and len(modules) == n  # 7 of 3 chunks of 3 periods
    np.testing.assert_array_equal(np.float32([r["reward"] for r in rewards]), run.reward[1])
    np.testing.assert_array_equal(np.float32([r["com"] for r in rewards]), run.com[1])
    q = np.float32([[list(m["q"].values()) for m in msg["modules"]] for msg in modules])
    np.testing.assert_array_equal(q, run.q[1])
    action = np.array([[m["action"] for m in msg["modules"]] for msg in modules])
    np.testing.assert_array_equal(action, run.action[1])
    # the float64 re-simulation follows the float32 run closely at first
    assert abs(rewards[0]["sim_reward"] - rewards[0]["reward"]) < 1e-4
    assert metadata["mjx_atron"]["trial"] == "1"
    assert len(by_topic(messages, "/tf")) == (2 + 7 * 1) * 10 + 1
    native_sim = np.float32([r["sim_reward"] for r in rewards])
    assert not np.array_equal(native_sim, run.reward[1])  # C MuJoCo drifts from the float32 run
    # --exact re-runs the trial's own MJX physics (same XLA flags as the run): bit-identical
    exact = tmp_path / "exact.mcap"
    r = cli("record", "--run", run_dir, "--trial", 1, "--fps", 10, "--exact", "--out", exact,
            "--quiet")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "bit-identical" in r.stdout
    _, exact_messages, _ = read(exact)
    exact_rewards = [json.loads(d) for _, d in by_topic(exact_messages, "/reward")]
    np.testing.assert_array_equal(
        np.float32([r["sim_reward"] for r in exact_rewards]), run.reward[1]
    )
    np.testing.assert_array_equal(np.float32([r["sim_com"] for r in exact_rewards]), run.com[1])
    assert len(by_topic(exact_messages, "/tf")) == len(by_topic(messages, "/tf"))
    # --minutes keeps the first periods only
    short = tmp_path / "short.mcap"
    r = cli_inline("record", "--run", run_dir, "--minutes", "0.05", "--out", short, "--quiet")
    assert r.returncode == 0, r.stderr
    _, messages, _ = read(short)
    rewards = [json.loads(d) for _, d in by_topic(messages, "/reward")]
    np.testing.assert_array_equal(np.float32([r["reward"] for r in rewards]), run.reward[0, :3])
    # bad replays: one line, exit 2
    bad = tmp_path / "x.mcap"
    assert_usage_error(
        cli_inline("record", "--run", run_dir, "--trial", 2, "--out", bad), "out of range"
    )
    assert_usage_error(
        cli_inline("record", "--run", run_dir, "--period", 3, "--out", tmp_path / "x.mcap"),
        "--period",
    )
    assert_usage_error(
        cli_inline(
            "record", "--run", run_dir, "--physics", "realistic", "--out", tmp_path / "x.mcap"
        ),
        "ussr2008",
    )
    assert_usage_error(
        cli_inline("record", "--run", run_dir, "--robot", "snake-4", "--out", tmp_path / "x.mcap"),
        "two-wheeler",
    )
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.parametrize(
    "args, words",
    [
        (["--robot", "two-wheeler", "--controller", "SR"], ["2 letters", "3 modules"]),
        (["--robot", "two-wheeler", "--controller", "SRX"], ["'X'", "wheel2"]),
        (["--controller", "SRL"], ["--robot"]),
        (["--robot", "two-wheeler"], ["--run", "--controller"]),
        (["--robot", "two-wheeler", "--controller", "SRL", "--minutes", "0.05"], ["period"]),
        (["--robot", "two-wheeler", "--controller", "SRL", "--fps", "0"], ["fps"]),
        (["--robot", "two-wheeler", "--controller", "SRL", "--fps", "150"], ["fps", "100"]),
        (["--robot", "nope", "--controller", "SRL"], ["nope"]),
        (["--run", "/nonexistent/run"], ["does not exist"]),
    ],
)
def test_record_bad_input_is_one_line(tmp_path, args, words):
    if "--fps" in args and "150" in args:
        args = [*args, "--physics", "ussr2008"]
    out = tmp_path / "x.mcap"
    assert_usage_error(cli_inline("record", *args, "--out", out), *words)
    assert not out.exists()


def test_record_refuses_an_existing_file_and_a_wrong_suffix(tmp_path):
    out = tmp_path / "old.mcap"
    out.write_bytes(b"keep me")
    assert_usage_error(
        cli_inline("record", "--robot", "two-wheeler", "--controller", "SRL", "--out", out),
        "exists",
    )
    assert out.read_bytes() == b"keep me"
    assert_usage_error(
        cli_inline(
            "record", "--robot", "two-wheeler", "--controller", "SRL", "--out", tmp_path / "a.bag"
        ),
        ".mcap",
    )
    not_run = tmp_path / "empty"
    not_run.mkdir()
    assert_usage_error(
        cli_inline("record", "--run", not_run, "--out", tmp_path / "b.mcap"), "run.json"
    )
