"""The engine switch: jax and warp behind one trial, budgets, their record, their errors."""

import json

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from cli_helpers import assert_usage_error, cli, cli_inline

from mjx_atron.core.packed import PackedRobot
from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim import physics as engine
from mjx_atron.sim.mjx import mjx
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot
from mjx_atron.sim.native import native_rollout
from mjx_atron.study.group import resume_check
from mjx_atron.study.results import RunFolderError
from mjx_atron.study.spec import SweepError, parse_sweep

needs_warp = pytest.mark.skipif(not engine.warp_available(), reason="warp-lang not installed")
# warp on a CPU: one 0.5 s period of the two-wheeler after a 0.2 s settle, in a block of 2 (its
# kernels compile once per machine into the warp cache beside jax's, then every run loads them;
# a step of warp's CPU kernels takes tens of ms)
WARP_RUN = ["run", "--robot", "two-wheeler", "--trials", "2", "--minutes", "0.01", "--period",
            "0.5", "--settle", "0.2", "--chunk", "3", "--lanes", "2", "--engine", "warp",
            "--quiet"]  # fmt: skip


def test_budgets_come_from_the_model_unless_given():
    tw = build_robot(get_robot("two-wheeler"))  # 3 modules: 6 hemispheres on the floor
    assert engine.budget_for(tw) == engine.Budget(contacts=24, rows=96)
    assert engine.budget_for(tw, contacts=10) == engine.Budget(10, 40)
    assert engine.budget_for(tw, rows=7) == engine.Budget(24, 7)
    walker = build_robot(get_robot("walker"))
    assert engine.budget_for(walker).contacts == 4 * 2 * walker.n_modules


def test_the_default_engine_here_is_jax_and_unknown_ones_are_refused():
    assert jax.default_backend() == "cpu"
    assert engine.default_engine() == "jax" == engine.resolve(None) == engine.resolve("jax")
    with pytest.raises(engine.EngineError, match="unknown engine 'cuda'"):
        engine.resolve("cuda")


def test_a_missing_warp_lang_is_a_one_line_error(tmp_path):
    # (cli hides warp-lang from its subprocess, as on a machine without it: command_env)
    r = cli(*WARP_RUN, "--out", tmp_path / "r")
    assert_usage_error(r, "warp-lang", "--engine jax")
    assert not (tmp_path / "r").exists()


def test_sweep_files_name_an_engine_and_budgets():
    base = {"name": "s", "minutes": 1, "grid": [{"robots": ["two-wheeler"],
            "strategies": ["normal"], "trials": 1}]}  # fmt: skip
    assert parse_sweep(base).engine is None
    s = parse_sweep(dict(base, engine="warp", max_contacts=40, max_rows=100))
    assert (s.engine, s.max_contacts, s.max_rows) == ("warp", 40, 100)
    with pytest.raises(SweepError, match="engine must be one of jax, warp, not 'cuda'"):
        parse_sweep(dict(base, engine="cuda"))
    with pytest.raises(SweepError, match="max_rows must be >= 0"):
        parse_sweep(dict(base, max_rows=-1))


def test_a_run_resumes_only_with_the_engine_it_was_started_with(tmp_path):
    recorded = {"status": "running", "layout": "chunks", "config": {"robot": "two-wheeler"}}
    (tmp_path / "run.json").write_text(json.dumps(recorded))
    # a folder from before engines were recorded ran the jax engine
    assert resume_check(tmp_path, {"config": {"robot": "two-wheeler", "engine": "jax"}})

    with pytest.raises(RunFolderError, match=r"engine='jax', not 'warp'.*\(--engine jax\)"):
        resume_check(tmp_path, {"config": {"robot": "two-wheeler", "engine": "warp"}})


def test_a_run_resumes_only_with_the_servo_gain_it_was_started_with(tmp_path):
    recorded = {"status": "running", "layout": "chunks", "config": {"physics": "ussr2008"}}
    (tmp_path / "run.json").write_text(json.dumps(recorded))
    # a folder from before the gain was recorded ran kv = 10, both presets' gain then
    assert resume_check(tmp_path, {"config": {"physics": "ussr2008", "motor_kv": 10.0}})
    with pytest.raises(RunFolderError, match=r"motor_kv=10.0, not 50.0"):
        resume_check(tmp_path, {"config": {"physics": "ussr2008", "motor_kv": 50.0}})


def test_bench_refuses_an_unknown_engine():
    assert_usage_error(cli_inline("bench", "--engine", "jax,cuda"), "unknown engine 'cuda'")


@needs_warp
def test_a_packed_world_past_warps_dense_limit_gets_the_sparse_jacobian():
    """The paper's 8 robots in one world (85 dofs): MuJoCo Warp refuses its dense Jacobian, so
    the warp engine puts a sparse copy; the robot's own model, and one robot alone, are kept.
    """
    names = ["quadrupedal", "two-wheeler", "snake-4", "bipedal", "crawler", "tripedal", "walker"]
    world = PackedRobot.build([build_robot(get_robot(n)) for n in names + ["quadrupedal"]])
    m = world.mj_model
    assert m.nv > engine.WARP_DENSE_NV_MAX and m.opt.jacobian == mujoco.mjtJacobian.mjJAC_DENSE
    with pytest.raises(ValueError, match="Dense is unsupported"):
        engine.put_model(m, impl="warp")
    sparse = engine.warp_model(m)
    assert sparse.opt.jacobian == mujoco.mjtJacobian.mjJAC_SPARSE
    assert m.opt.jacobian == mujoco.mjtJacobian.mjJAC_DENSE and sparse.nv == m.nv
    physics = engine.WarpPhysics(world, TrialConfig(engine="warp"))
    data = physics.make_data(m, physics.put_model(m), worlds=2)
    assert data.qpos.shape == (m.nq,)
    alone = build_robot(get_robot("walker")).mj_model
    assert engine.warp_model(alone) is alone


@pytest.mark.slow
@needs_warp
def test_warp_steps_the_physics_of_native_mujoco():
    """The warp engine's step (vmapped, one world) against C MuJoCo, as the jax engine's is in
    test_physics: every module turning for a 3.5 s period of the two-wheeler.
    """
    robot = build_robot(get_robot("two-wheeler"))
    config = TrialConfig(period_s=3.5, settle_s=0.3, engine="warp")
    acts = np.ones((1, robot.n_modules), int)
    q_native, _ = native_rollout(robot, config, acts)
    trial = Trial(robot, config)

    @jax.jit
    @jax.vmap
    def roll(_):
        d = trial.engine.make_data(robot.mj_model, trial.mx, 1)

        d = mjx.forward(trial.mx, d)
        d = trial.run_physics(d, jnp.zeros(trial.n_modules, jnp.int32), trial.settle_steps)
        d, qs = trial.run_physics(d, jnp.asarray(acts[0], jnp.int32), trial.period_steps, 1)
        return qs

    q = np.asarray(roll(jnp.arange(1))[0])
    assert np.abs(q_native[:, robot.joint_qpos]).max() > 1.0  # the joints really turned
    np.testing.assert_allclose(q[:, :3], q_native[:, :3], atol=1e-3)
    np.testing.assert_allclose(q[:, robot.joint_qpos], q_native[:, robot.joint_qpos], atol=2e-3)


@pytest.mark.slow
@needs_warp
def test_a_warp_run_records_its_engine_budget_and_use(tmp_path):
    out = tmp_path / "r"
    r = cli(*WARP_RUN, "--out", out, warp=True)
    assert r.returncode == 0, r.stderr
    meta = json.loads((out / "run.json").read_text())
    assert meta["config"]["engine"] == "warp" and meta["config"]["settle_s"] == 0.2
    assert meta["config"]["budget"] == {"contacts_per_world": 24, "rows_per_world": 96}
    use = meta["timing"]["budget_use"]
    assert use["worlds"] == 2
    # the two-wheeler stands on its hemispheres: some contacts, within the budget
    assert 0 < use["peak_contacts_of_batch"] <= 2 * 24 and 0 < use["peak_rows_of_world"] <= 96
    assert np.isfinite(np.load(out / "reward.npy")).all()


@pytest.mark.slow
@needs_warp
def test_a_step_past_the_warp_budget_is_a_one_line_error_naming_the_flag(tmp_path):
    out = tmp_path / "r"
    r = cli(*WARP_RUN, "--max-contacts", "1", "--out", out, warp=True)
    assert_usage_error(r, "contacts", "--max-contacts", "nothing was kept")
    assert not out.exists()  # the same command with a larger budget runs as if new
    r = cli(*WARP_RUN, "--max-rows", "2", "--out", out, warp=True)
    assert_usage_error(r, "constraint rows", "--max-rows")
