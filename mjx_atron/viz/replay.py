"""Exact replay of a run's trial: its whole block re-run through MJX, every step's qpos kept.

A run computes its trials in blocks of `lanes` (run.json); re-running the trial's block with the
same trials in the same lanes, with the same MJX program plus a qpos trace, reproduces the run's
physics bit for bit on the same kind of device (checked against the recorded rewards, which
`exact_trajectory` compares and reports). The trace is one qpos per physics step, float32.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import jax
import numpy as np

from mjx_atron.batch.runner import pad_lanes
from mjx_atron.core.trial import Trial
from mjx_atron.sim.presets import DEFAULT_PRESET
from mjx_atron.study.spec import TrialSpec, spec_params, trial_keys

REPLAY_CHUNK = 8  # periods per compiled replay chunk (memory: chunk x period steps x nq x lanes)


@dataclass
class Trajectory:
    qpos: np.ndarray  # (settle + periods x period steps + 1, nq): the state after every step
    com: dict[int, np.ndarray]  # step -> centre of mass (after the settling, and period ends)
    reward: np.ndarray  # (periods,) the replay's rewards (m)
    matches_run: bool  # the replay's rewards equal the run's, bit for bit


def trial_spec(row: dict, period_s: float) -> TrialSpec:
    q = row.get("q_init")
    return TrialSpec(
        int(row["index"]),
        row["robot"],
        row["strategy"],
        float(row["alpha"]),
        float(row["epsilon"]),
        int(row["seed"]),
        tuple(q) if q else None,
        int(row.get("cell", 0)),
        row.get("physics", DEFAULT_PRESET),
        tuple(row.get("faults") or ()),
        float(row.get("reward_delay") or 0.0),
        float(row.get("reward_noise") or 0.0),
        row.get("reward_from") or "",
        row.get("initial_phase") or "forced",
        row.get("reward_unit") or "m",
        period_s,
    )


def exact_trajectory(clip, run) -> Trajectory:
    """Replay the block of run's trial clip.trial for clip.n_periods periods; keep its lane."""
    robot, morph = clip.robot, clip.morph
    lanes = int(run.meta.get("lanes") or len(run.trials))
    trial = Trial(robot, clip.config).sized(lanes)
    block, lane = divmod(clip.trial, lanes)
    rows = run.trials[block * lanes : (block + 1) * lanes]
    specs = [trial_spec(r, clip.config.period_s) for r in rows]
    params = spec_params(specs, morph)
    keys, params = pad_lanes(trial_keys(specs), params, lanes)

    def chunk(state, params):
        def body(s, _):
            s, rec, qpos = trial.step(s, params, trace_every=1)
            return s, (rec.reward, rec.com, qpos)

        return jax.lax.scan(body, state, None, REPLAY_CHUNK)

    init = jax.jit(jax.vmap(lambda k, p: trial.init(k, p, trace_every=1)))
    step = jax.jit(jax.vmap(chunk))
    state, settle = init(keys, params)
    qpos = [np.asarray(trial.robot.mj_model.qpos0)[None], np.asarray(settle[lane])]
    com = {trial.settle_steps: np.asarray(state.com[lane], np.float64)}
    rewards = []
    n_settle, n_period = trial.settle_steps, trial.period_steps
    for start in range(0, clip.n_periods, REPLAY_CHUNK):
        state, (reward, c, q) = step(state, params)
        reward, c, q = np.asarray(reward[lane]), np.asarray(c[lane]), np.asarray(q[lane])
        k = min(REPLAY_CHUNK, clip.n_periods - start)
        for j in range(k):
            com[n_settle + (start + j + 1) * n_period] = c[j].astype(np.float64)
        rewards.append(reward[:k])
        qpos.append(q[:k].reshape(-1, q.shape[-1]))
    reward = np.concatenate(rewards)
    recorded = run.reward[clip.trial, : clip.n_periods]
    return Trajectory(
        qpos=np.concatenate(qpos).astype(np.float64),
        com=com,
        reward=reward,
        matches_run=bool(np.array_equal(reward, recorded)),
    )


class TrajectorySim:
    """A precomputed trajectory behind NativeSim's interface (`run`, `data.qpos/subtree_com`)."""

    def __init__(self, traj: Trajectory):
        self.traj = traj
        self.step = 0
        self._update()

    def _update(self) -> None:
        com = self.traj.com.get(self.step)
        self.data = SimpleNamespace(
            qpos=self.traj.qpos[self.step], subtree_com=None if com is None else com[None]
        )

    def run(self, action, n_steps: int, trace: list | None = None) -> None:
        if trace is not None:
            trace.extend(self.traj.qpos[self.step + 1 : self.step + 1 + n_steps])
        self.step += n_steps
        self._update()
