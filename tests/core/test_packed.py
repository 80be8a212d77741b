"""Packed worlds: several robots in one MJX world, each its own experiment, in ordinary folders."""

import json

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from run_checks import assert_same_runs

import mjx_atron
from mjx_atron.batch import programs
from mjx_atron.core import learner
from mjx_atron.core.learner import stack_params, strategy_params, trial_key
from mjx_atron.core.packed import PackedRobot, PackedTrial
from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim.model import MOTOR_SPEED, build_mjcf, build_robot
from mjx_atron.sim.morphology import get_robot
from mjx_atron.sim.native import NativeSim, native_rollout
from mjx_atron.study import pack as pack_module
from mjx_atron.study import results as results_module
from mjx_atron.study import sweep as sweep_module
from mjx_atron.study.results import RunFolderError
from mjx_atron.study.spec import pack_order, parse_sweep
from mjx_atron.study.sweep import execute_sweep, pack_groups

PACK = ["walker", "two-wheeler", "quadrupedal"]


def packed(names=PACK, physics="realistic"):
    return PackedRobot.build([build_robot(get_robot(n), physics) for n in names])


def test_packed_model_holds_each_robot_apart_on_one_floor():
    world = packed()
    m = world.mj_model
    alone = [mujoco.MjModel.from_xml_string(build_mjcf(get_robot(n), world.preset)) for n in PACK]
    assert m.nv == sum(a.nv for a in alone) and m.nu == sum(a.nu for a in alone)
    assert m.opt.jacobian == mujoco.mjtJacobian.mjJAC_DENSE
    assert world.module_ranges == [(0, 12), (12, 15), (15, 23)]
    assert len(world.root_bodies) == 3 and len(world.root_xyz_qpos) == 9
    # hemispheres collide with the floor only: no pair of two robots' geoms can ever touch
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    for g in world.hemisphere_geoms:
        assert m.geom_contype[g] & m.geom_conaffinity[floor] or (
            m.geom_contype[floor] & m.geom_conaffinity[g]
        )
        for h in world.hemisphere_geoms:
            assert not (m.geom_contype[g] & m.geom_conaffinity[h])
    # each member's maps name its own joints and geoms, in the order its robot alone has them
    for r, member in enumerate(world.members):
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in member.joint_ids]
        assert names == [f"r{r}/{mod.name}" for mod in member.morph.modules]
        assert member.hemisphere_dof_mask.shape == (2 * member.n_modules, m.nv)


def test_packed_world_moves_each_robot_as_it_moves_alone():
    """Native MuJoCo, 2 s of fixed motor commands: every robot's centre of mass where it goes
    alone: in float64 the one coupling, one solve for the whole world, changes nothing that
    shows (measured 1e-13 m after 2 s; the tolerance leaves room for other CPUs' rounding).
    """
    world = packed()
    m = world.mj_model
    d = mujoco.MjData(m)
    signs = np.random.default_rng(1).choice([-1.0, 1.0], m.nu)
    d.ctrl[:] = signs * MOTOR_SPEED
    mujoco.mj_step(m, d, 400)
    mujoco.mj_forward(m, d)
    at = 0
    for r, member in enumerate(world.members):
        a = mujoco.MjModel.from_xml_string(build_mjcf(member.morph, world.preset))
        da = mujoco.MjData(a)
        da.ctrl[:] = d.ctrl[at : at + a.nu]
        at += a.nu
        start = mujoco.MjData(a)
        mujoco.mj_forward(a, start)
        mujoco.mj_step(a, da, 400)
        mujoco.mj_forward(a, da)
        moved = np.linalg.norm(da.subtree_com[0] - start.subtree_com[0])
        assert moved > 0.01, member.morph.name
        err = np.linalg.norm(d.subtree_com[world.root_bodies[r]] - da.subtree_com[0])
        assert err < 1e-6 * moved, (member.morph.name, err, moved)


@pytest.mark.slow
def test_members_of_a_pack_keep_their_own_streams_and_rewards():
    """Each member chooses what its own key says (the three periods of the initial phase: each
    module's random order of the actions, as alone), and the two-wheeler's rewards are the ones
    it earns alone with those actions in C MuJoCo (float64): within 5% (measured 3.4% at most).
    The snake is chaotic here, so only its choices are compared: one of its trials gets 0.0439
    m in the pack and with MJX's converged solve (50 iterations) alone, 0.0412 m in C MuJoCo and
    with MJX's 6 iterations alone; its third reward moves 20% when its start moves 1e-7 m.
    """
    config = TrialConfig(period_s=0.5, settle_s=0.2)
    names = ["two-wheeler", "snake-4"]
    robots = [build_robot(get_robot(n)) for n in names]
    keys = jnp.stack([jnp.stack([trial_key(7, i, n) for n in names]) for i in range(2)])
    params = tuple(
        stack_params([strategy_params("accelerated", 0.1, 0.2, r.n_modules)] * 2) for r in robots
    )
    trial = PackedTrial(PackedRobot.build(robots), config)

    def one(key, p):
        return jax.lax.scan(lambda s, _: trial.step(s, p), trial.init(key, p), None, 3)[1]

    records = jax.jit(jax.vmap(one))(keys, params)
    for r, robot in enumerate(robots):
        for i in range(2):
            _, k_order = jax.random.split(keys[i, r])
            own = jax.tree.map(lambda x, i=i: x[i], params[r])
            order = learner.init(k_order, own).init_order
            np.testing.assert_array_equal(records[r].action[i], np.asarray(order).T)
            _, com = native_rollout(robot, config, records[r].action[i])
            start = NativeSim(robot, config).settle().data.subtree_com[0]
            native = np.linalg.norm(np.diff(np.vstack([start, com]), axis=0), axis=1)
            assert np.all(np.asarray(records[r].reward[i]) > 0)
            if names[r] == "two-wheeler":
                np.testing.assert_allclose(records[r].reward[i], native, rtol=0.05)


def test_pack_order_puts_the_member_with_most_trials_first():
    assert pack_order([30, 40, 30, 40]) == [1, 3, 0, 2]


SWEEP = {
    "name": "pk",
    "minutes": 0.05,  # 6 periods of 0.5 s, two chunks: five sweeps of half the steps of 1 s ones
    "period_s": 0.5,
    "settle_s": 0.2,
    "chunk_periods": 3,
    "seed": 4,
    "grid": [
        {"robots": ["two-wheeler"], "strategies": ["normal", "accelerated"], "trials": 5},
        {"robots": ["snake-4"], "strategies": ["accelerated"], "trials": 3},
    ],
}


@pytest.mark.slow
def test_packed_sweep_writes_ordinary_group_folders_and_resumes_bit_identically(
    tmp_path, monkeypatch
):
    sweep = parse_sweep(SWEEP, "pk.toml")
    assert pack_groups(sweep, 4) == {
        "realistic": [["two-wheeler__realistic", "snake-4__realistic"]]
    }
    assert pack_groups(sweep, 1) == {
        "realistic": [["two-wheeler__realistic"], ["snake-4__realistic"]]
    }
    ref = execute_sweep(sweep, tmp_path / "ref", "# pk\n", progress=False, pack=2)
    results = mjx_atron.load_run(ref)
    assert sorted(results.runs) == ["snake-4__realistic", "two-wheeler__realistic"]
    snake = mjx_atron.load_run(ref, robot="snake-4")
    assert snake.reward.shape == (3, 6) and np.isfinite(snake.reward).all()
    meta = json.loads((ref / "groups" / "snake-4__realistic" / "run.json").read_text())
    assert meta["pack"] == {"members": ["two-wheeler__realistic", "snake-4__realistic"],
                            "index": 1}  # fmt: skip
    assert json.loads((ref / "sweep.json").read_text())["pack"] == 2

    # stopped just after the pack finished, before the loop reached its second member: sweep.json
    # says both are complete (its programs are compiled already: ~12 s on the 2-core CPU)
    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_module, "describe_velocity", stop)
    with pytest.raises(KeyboardInterrupt):
        execute_sweep(sweep, tmp_path / "stopped", "# pk\n", progress=False, pack=2)
    monkeypatch.undo()
    stopped = json.loads((tmp_path / "stopped" / "sweep.json").read_text())
    assert stopped["status"] != "complete"
    assert {g: m["status"] for g, m in stopped["groups"].items()} == {
        "two-wheeler__realistic": "complete",
        "snake-4__realistic": "complete",
    }

    # stop after the first chunk (the first of two), then resume: the same numbers
    out = tmp_path / "out"
    real_add = pack_module.PackWriter.add_chunk
    calls = []

    def add_then_die(self, block, start, records, checkpoint):
        real_add(self, block, start, records, checkpoint)
        calls.append(block)
        if len(calls) == 1:
            raise KeyboardInterrupt

    monkeypatch.setattr(pack_module.PackWriter, "add_chunk", add_then_die)
    with pytest.raises(KeyboardInterrupt):
        execute_sweep(sweep, out, "# pk\n", progress=False, pack=2)
    monkeypatch.undo()
    with pytest.raises(RunFolderError, match="--pack"):
        execute_sweep(sweep, out, "# pk\n", progress=False, resume=True)
    before = (out / "sweep.json").read_text()
    known = set(programs._memory)
    (interrupted,) = json.loads(before)["calls"]  # timed though interrupted
    assert interrupted["wall_s"] > 0
    execute_sweep(sweep, out, "# pk\n", progress=False, resume=True, pack=2)
    assert set(programs._memory) == known  # no program traced again
    manifest = json.loads((out / "sweep.json").read_text())
    assert len(manifest["resumes"]) == 1 and len(manifest["calls"]) == 2
    assert manifest["calls"][0] == interrupted and "untimed_commands" not in manifest
    for group, n in (("two-wheeler__realistic", 10), ("snake-4__realistic", 3)):
        meta = json.loads((out / "groups" / group / "run.json").read_text())
        first, second = (c["trial_periods"] for c in meta["calls"])  # each call's share
        assert 0 < first < n * 6 and first + second == n * 6, meta["calls"]
    for group in ("two-wheeler__realistic", "snake-4__realistic"):
        assert_same_runs(ref / "groups" / group, out / "groups" / group)

    # stopped while the pack's folders were being started: the first member has its run.json,
    # the second's folder is still empty; resume starts it in the first one's lanes
    out = tmp_path / "out-starting"
    real_init, made = results_module.RunWriter.__init__, []

    def second_dies(self, *args, **kwargs):
        if made:
            raise KeyboardInterrupt
        made.append(real_init(self, *args, **kwargs))

    monkeypatch.setattr(results_module.RunWriter, "__init__", second_dies)
    with pytest.raises(KeyboardInterrupt):
        execute_sweep(sweep, out, "# pk\n", progress=False, pack=2)
    monkeypatch.undo()
    first, second = (out / "groups" / g for g in ("two-wheeler__realistic", "snake-4__realistic"))
    assert (first / "run.json").is_file() and list(second.iterdir()) == []
    execute_sweep(sweep, out, "# pk\n", progress=False, resume=True, pack=2)
    for group in ("two-wheeler__realistic", "snake-4__realistic"):
        assert_same_runs(ref / "groups" / group, out / "groups" / group)
