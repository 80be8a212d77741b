"""Replays of a robot (a fixed controller or a recorded trial) and their MCAP recordings.

A *clip* is a robot, its physics and period, and one action per module for each period: either
a fixed controller (`--controller SRL`: every period the same) or the recorded actions of one
trial of a run folder. `playback` re-simulates it in C MuJoCo with the engine's action rules
(reference.NativeSim): the settle phase, then the periods, and yields the state at a given frame
rate and a record at the end of every period.

`write_mcap` writes that playback as an MCAP file that Foxglove shows without setup:

    /robot      foxglove.SceneUpdate, once at t = 0: each hemisphere as a triangle mesh of its
                dome (the compiled MuJoCo mesh, its convex hull), in the geom's colour, with its
                yellow mark, locked to the hemisphere's frame
    /tf         foxglove.FrameTransforms, every frame: world -> "<module>/north", world ->
                "<module>/south" (the hemisphere geoms' poses) and world -> "com" (the centre of
                mass, no rotation: choose it as the 3-D panel's display frame to follow the robot)
    /floor      foxglove.SceneUpdate, every period: a 10 cm grid on the floor around the robot
    /com_path   foxglove.SceneUpdate, every period: the centre of mass's path so far (a line)
    /reward     JSON (schema mjx_atron.PeriodReward), every period end: period, reward (m),
                velocity (m/s), sim_reward and sim_velocity (this re-simulation), com, sim_com
    /modules    JSON (schema mjx_atron.ModulesPeriod), every period end: each module's action in
                that period and its Q values after the period's update (null for a controller)

For a replayed trial, /reward's reward and com and /modules' actions and Q are the run folder's
numbers, exactly; sim_reward and sim_com are this float64 re-simulation's, which follows the
run's float32 MJX physics closely for a period or two and then drifts (contacts are chaotic).

Time: log time = publish time = simulated nanoseconds since the simulation began (no epoch
offset, so Foxglove shows 1970-01-01 00:00:00 at the start; read it as elapsed time). The first
settle_s seconds (2 s) are the settle phase with every module at home; period k (from 0) runs
from settle_s + k period_s to settle_s + (k + 1) period_s. A frame's time is the exact time of
the physics step it shows: frame f is step round(f / (fps dt)), so frames are 1/fps apart to
within half a step.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np

from mjx_atron.batch.provenance import __version__
from mjx_atron.core.defaults import PERIOD_S, REWARD, SETTLE_S
from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim.actions import ACTION_LETTERS, ACTION_NAMES
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import Morphology, parse_morphology
from mjx_atron.sim.native import NativeSim
from mjx_atron.sim.presets import DEFAULT_PRESET
from mjx_atron.study.results import Run, RunFolderError, load_run
from mjx_atron.viz.replay import TrajectorySim, exact_trajectory

PATH_POINTS = 500  # at most this many points in a /com_path message
PATH_DT = 0.25  # s between the path's points, doubled whenever it grows past PATH_POINTS
FLOOR_HALF = 1.0  # m: the /floor grid spans the robot's centre of mass +- this
FLOOR_CELL = 0.1  # m


class ClipError(ValueError):
    """A clip that cannot be made from what was asked: one line for the user."""


@dataclasses.dataclass
class Clip:
    """What to replay: a robot, its physics and period, and the actions of every period."""

    morph: Morphology
    physics: str
    config: TrialConfig
    actions: np.ndarray  # (P, M) int: 0 HomeStop, 1 RightRotate, 2 LeftRotate
    recorded: dict | None = None  # reward (P,), q (P, M, 3), com (P, 3) of a run's trial
    source: str = ""  # one line: where the actions came from
    trial: int | None = None
    run_path: Path | None = None
    trajectory: object = None  # replay.Trajectory: the run's own MJX physics (--exact)

    @property
    def n_periods(self) -> int:
        return len(self.actions)

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_robot"}

    @property
    def robot(self):
        if not hasattr(self, "_robot"):

            self._robot = build_robot(self.morph, self.physics)
        return self._robot



def periods_in(minutes: float, period_s: float) -> int:
    """Whole periods in `minutes` (as `mjx-atron run` counts them)."""
    return int(math.floor(minutes * 60.0 / period_s + 1e-9))


def parse_controller(text: str, morph: Morphology) -> np.ndarray:
    """One letter a module (S HomeStop, R RightRotate, L LeftRotate; commas and spaces ignored)."""
    letters = "".join(ch for ch in text if ch not in ", ").upper()
    names = ", ".join(m.name for m in morph.modules)
    if len(letters) != morph.n_modules:
        raise ClipError(
            f"--controller {text!r} has {len(letters)} letters but {morph.name} has "
            f"{morph.n_modules} modules ({names}): give one of S, R, L for each"
        )
    for i, ch in enumerate(letters):
        if ch not in ACTION_LETTERS:
            raise ClipError(
                f"--controller letter {ch!r} (module {morph.modules[i].name}) is not S "
                "(HomeStop), R (RightRotate) or L (LeftRotate)"
            )
    action = np.array([ACTION_LETTERS.index(ch) for ch in letters], np.int32)
    for i, m in enumerate(morph.modules):
        if m.disabled and action[i] != 0:
            raise ClipError(f"module {m.name} is disabled; its --controller letter must be S")
    return action


def controller_clip(
    morph: Morphology,
    controller: str,
    minutes: float = 1.0,
    physics: str = DEFAULT_PRESET,
    period_s: float = PERIOD_S,
    settle_s: float = SETTLE_S,
    reward: str = REWARD,
) -> Clip:
    """The same action of every module in every period, for `minutes`."""
    action = parse_controller(controller, morph)
    n = periods_in(minutes, period_s)
    if n < 1:
        raise ClipError(f"--minutes {minutes:g} is shorter than one {period_s:g} s period")
    letters = "".join(ACTION_LETTERS[a] for a in action)

    return Clip(
        morph=morph,
        physics=physics,
        config=TrialConfig(period_s=period_s, settle_s=settle_s, reward=reward),
        actions=np.tile(action, (n, 1)),
        source=f"controller {letters}",
    )


def run_clip(
    run_dir,
    trial: int = 0,
    minutes: float | None = None,
    morph: Morphology | None = None,
    physics: str | None = None,
    exact: bool = False,
    engine: str | None = None,
) -> Clip:
    """One trial of a run folder: its robot, physics, period, and recorded actions and rewards.

    `morph` and `physics`, when given, must be the run's. `minutes` keeps the first periods only.
    exact: replay the run's own MJX physics (replay.exact_trajectory) instead of C MuJoCo, with
    the run's engine and budgets (or `engine`, which is then no longer the run's own motion).
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ClipError(f"run folder {run_dir} does not exist")
    try:
        run = load_run(run_dir)
        if not isinstance(run, Run):  # a sweep folder: one (robot, physics) group of it
            if morph is None:
                raise ClipError(
                    f"{run_dir} is a sweep folder: add --robot NAME (and --physics) to pick a run"
                )
            run = load_run(run_dir, robot=morph.name, physics=physics)
        config = run.meta["config"]
        run_morph = parse_morphology(config["morphology"], source=str(run_dir / "run.json"))
        run_physics = str(config["physics"])
        period_s = float(config["period_s"])
        settle_s = float(config.get("settle_s", SETTLE_S))
        reward = str(config.get("reward", REWARD))
        budget = config.get("budget") or {}
        trial_config = dict(
            period_s=period_s, settle_s=settle_s, reward=reward,
            engine=engine or str(config.get("engine", "jax")),
            contacts=int(budget.get("contacts_per_world", 0)),
            rows=int(budget.get("rows_per_world", 0)),
        )  # fmt: skip
    except (RunFolderError, ClipError):
        raise
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ClipError(f"{run_dir} is not a readable run folder: {e}") from None
    n_trials, n_done = run.reward.shape[:2]
    if not 0 <= trial < n_trials:
        raise ClipError(
            f"--trial {trial} is out of range: {run_dir} has {n_trials} trial"
            f"{'s' if n_trials != 1 else ''} (0..{n_trials - 1})"
        )
    if n_done < 1:
        raise ClipError(f"{run_dir} holds no finished period yet")
    if morph is not None and morph.to_dict() != run_morph.to_dict():
        raise ClipError(
            f"{run_dir} holds robot {run_morph.name!r}, not {morph.name!r}; leave out "
            "--robot/--morphology to replay it"
        )
    if physics is not None and physics != run_physics:
        raise ClipError(f"{run_dir} ran {run_physics!r} physics, not {physics!r}")
    n = n_done
    if minutes is not None:
        n = periods_in(minutes, period_s)
        if n < 1:
            raise ClipError(f"--minutes {minutes:g} is shorter than one {period_s:g} s period")
        n = min(n, n_done)
    row = run.trials[trial]
    if not exact and (row.get("faults") or row.get("reward_delay")):
        raise ClipError(f"trial {trial} of {run_dir} ran with faults or a late reward, which "
                        "its recorded actions do not show; replay it with --exact")  # fmt: skip
    actions = np.asarray(run.action[trial, :n], np.int32)
    if actions.shape[1] != run_morph.n_modules or actions.min() < 0 or actions.max() > 2:
        raise ClipError(f"{run_dir}: action.npy does not fit {run_morph.name}")

    clip = Clip(
        morph=run_morph,
        physics=run_physics,
        config=TrialConfig(**trial_config),
        actions=actions,
        recorded={
            "reward": np.asarray(run.reward[trial, :n]),
            "q": np.asarray(run.q[trial, :n]),
            "com": np.asarray(run.com[trial, :n]),
        },
        source=f"trial {trial} of {run_dir}",
        trial=trial,
        run_path=run_dir,
    )
    if exact:

        clip.trajectory = exact_trajectory(clip, run)
        # warp's reruns differ from run to run (atomic contact writes); jax's only by device
        why = "warp reruns differ" if clip.config.engine == "warp" else "device?"
        how = "bit-identical to" if clip.trajectory.matches_run else f"NOT identical to ({why})"
        clip.source += f", its MJX physics re-run exactly ({how} the recorded rewards)"
    return clip


# -- playback ---------------------------------------------------------------------------------


@dataclasses.dataclass
class Frame:
    """The simulated state at one frame time; `data` is valid until the next frame is yielded."""

    index: int
    step: int  # physics steps since the simulation began
    time_ns: int
    period: int  # the period in progress (-1 while settling; the last period at the very end)
    action: np.ndarray  # (M,) the actions of that period (HomeStop while settling)
    data: mujoco.MjData  # qpos of this step, mj_forward done (qvel zero)


@dataclasses.dataclass
class PeriodEnd:
    """What one period did: the reward and Q (recorded ones for a replayed trial) and the sim's."""

    index: int
    start_ns: int
    end_ns: int
    action: np.ndarray  # (M,)
    reward: float  # m: the run's recorded reward, or the re-simulated one for a controller
    sim_reward: float  # m: this re-simulation's (engine rule: subtree_com[0] after each step)
    com: np.ndarray  # (3,) at the end: recorded, or the re-simulated one
    sim_com: np.ndarray
    q: np.ndarray | None  # (M, 3) after the period's update (a run's trial only)


def frame_steps(n_first: int, n_last: int, fps: float, dt: float) -> np.ndarray:
    """Steps of the frames from step n_first to n_last (both included), 1/fps s apart."""
    n_frames = int(math.floor((n_last - n_first) * dt * fps + 1e-6)) + 1
    steps = n_first + np.round(np.arange(n_frames) / (fps * dt)).astype(np.int64)
    return np.minimum(steps, n_last)


def check_fps(clip: Clip, fps: float) -> None:
    dt = clip.robot.preset.timestep
    if fps * dt > 1.0 + 1e-9:
        raise ClipError(
            f"--fps {fps:g} is faster than the physics: at most {1 / dt:g} with "
            f"{clip.physics} physics ({dt * 1000:g} ms steps)"
        )


def playback(clip: Clip, fps: float, include_settle: bool = True) -> Iterator[Frame | PeriodEnd]:
    """Re-simulate the clip: Frames at `fps` (from t = 0, or from the first period) in time order,
    and a PeriodEnd after each period, yielded before the frame of the period's last step.
    """
    check_fps(clip, fps)
    robot, config = clip.robot, clip.config
    model = robot.mj_model
    dt = robot.preset.timestep
    dt_ns = int(round(dt * 1e9))
    n_settle, n_period = config.settle_steps(robot), config.period_steps(robot)
    n_total = n_settle + clip.n_periods * n_period
    steps = frame_steps(0 if include_settle else n_settle, n_total, fps, dt)
    if clip.trajectory is not None:

        sim = TrajectorySim(clip.trajectory)
    else:
        sim = NativeSim(robot, config)
    scratch = mujoco.MjData(model)
    hold = np.zeros(robot.n_modules, np.int32)
    state = {"next": 0}

    def period_of(step: int) -> int:
        if step < n_settle:
            return -1
        return min((step - n_settle) // n_period, clip.n_periods - 1)

    def frames_upto(base: int, qpos: list) -> Iterator[Frame]:
        # qpos[j] is the state after step base + j
        while state["next"] < len(steps) and steps[state["next"]] <= base + len(qpos) - 1:
            step = int(steps[state["next"]])
            scratch.qpos[:] = qpos[step - base]
            scratch.qvel[:] = 0.0
            mujoco.mj_forward(model, scratch)
            p = period_of(step)
            yield Frame(
                index=state["next"],
                step=step,
                time_ns=step * dt_ns,
                period=p,
                action=hold if p < 0 else clip.actions[p],
                data=scratch,
            )
            state["next"] += 1

    def distance(a, b) -> float:
        delta = b - a
        if config.reward == "horizontal":
            delta = delta[:2]
        return float(np.linalg.norm(delta))

    trace = [sim.data.qpos.copy()]
    sim.run(hold, n_settle, trace)
    yield from frames_upto(0, trace)
    com = sim.data.subtree_com[0].copy()
    for k, action in enumerate(clip.actions):
        base = n_settle + k * n_period
        trace = [trace[-1]]
        sim.run(action, n_period, trace)
        # frames inside the period, then its record, then the frame of its last step
        yield from frames_upto(base, trace[:-1])
        sim_com = sim.data.subtree_com[0].copy()
        sim_reward = distance(com, sim_com)
        if clip.trajectory is not None:  # the replayed MJX reward itself, not recomputed
            sim_reward = float(clip.trajectory.reward[k])
        com = sim_com
        rec = clip.recorded
        yield PeriodEnd(
            index=k,
            start_ns=base * dt_ns,
            end_ns=(base + n_period) * dt_ns,
            action=np.asarray(action),
            reward=float(rec["reward"][k]) if rec else sim_reward,
            sim_reward=sim_reward,
            com=np.asarray(rec["com"][k], np.float64) if rec else sim_com,
            sim_com=sim_com,
            q=np.asarray(rec["q"][k]) if rec else None,
        )
        yield from frames_upto(base, trace)


# -- MCAP -------------------------------------------------------------------------------------

REWARD_SCHEMA = {
    "title": "mjx_atron.PeriodReward",
    "description": "What one learning period did; published at the period's end.",
    "type": "object",
    "properties": {
        "period": {"type": "integer", "description": "period index from 0"},
        "start_s": {"type": "number", "description": "sim time at the period's start (s)"},
        "end_s": {"type": "number", "description": "sim time at the period's end (s)"},
        "reward": {
            "type": "number",
            "description": "metres the centre of mass moved in the period (the run's, if replayed)",
        },
        "velocity": {"type": "number", "description": "reward / period length (m/s)"},
        "sim_reward": {"type": "number", "description": "reward in this re-simulation (m)"},
        "sim_velocity": {"type": "number", "description": "sim_reward / period length (m/s)"},
        "com": {
            "type": "array",
            "items": {"type": "number"},
            "description": "centre of mass at the end (m; the run's, if replayed)",
        },
        "sim_com": {"type": "array", "items": {"type": "number"}},
        "source": {"type": "string"},
    },
    "required": ["period", "reward", "velocity", "sim_reward"],
}

MODULES_SCHEMA = {
    "title": "mjx_atron.ModulesPeriod",
    "description": "Each module's action in one period and its Q after the period's update.",
    "type": "object",
    "properties": {
        "period": {"type": "integer"},
        "start_s": {"type": "number"},
        "end_s": {"type": "number"},
        "modules": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "index": {"type": "integer"},
                    "name": {"type": "string"},
                    "action": {
                        "type": "integer",
                        "description": "0 HomeStop, 1 RightRotate, 2 LeftRotate",
                    },
                    "action_name": {"type": "string"},
                    "q": {
                        "type": ["object", "null"],
                        "description": "Q after the update (null for a fixed controller)",
                        "properties": {name: {"type": "number"} for name in ACTION_NAMES},
                    },
                },
            },
        },
    },
    "required": ["period", "modules"],
}


def _timestamp(ns: int):
    from foxglove.messages import Timestamp

    return Timestamp(int(ns // 1_000_000_000), int(ns % 1_000_000_000))


def _quat_xyzw(xmat) -> tuple[float, float, float, float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(xmat, np.float64).reshape(9))
    return float(q[1]), float(q[2]), float(q[3]), float(q[0])


def hemisphere_names(robot) -> list[str]:
    """Frame names of the hemispheres, in hemisphere order: "<module>/north", "<module>/south"."""
    m = robot.mj_model
    return [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g)) for g in robot.hemisphere_geoms]


def hull_mesh(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(points, triangles) of the convex hull of `vertices`, each triangle wound outward."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(vertices)
    tris = hull.simplices.copy()
    for t, (tri, eq) in enumerate(zip(tris, hull.equations, strict=True)):
        a, b, c = vertices[tri]
        if np.cross(b - a, c - a) @ eq[:3] < 0:
            tris[t] = tri[[0, 2, 1]]
    return np.asarray(vertices, np.float64), tris


def robot_scene(robot):
    """The /robot SceneUpdate: a mesh entity for each hemisphere, locked to its frame."""
    from foxglove.messages import (
        Color,
        KeyValuePair,
        Point3,
        Pose,
        Quaternion,
        SceneEntity,
        SceneUpdate,
        SpherePrimitive,
        TriangleListPrimitive,
        Vector3,
    )

    m = robot.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    entities = []
    for name, g in zip(hemisphere_names(robot), robot.hemisphere_geoms, strict=True):
        mesh = m.geom_dataid[g]
        start = m.mesh_vertadr[mesh]
        points, tris = hull_mesh(np.asarray(m.mesh_vert[start : start + m.mesh_vertnum[mesh]]))
        r, gr, b, a = (float(v) for v in m.geom_rgba[g])
        mark = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{name}/mark")
        rot = d.geom_xmat[g].reshape(3, 3)
        mark_pos = rot.T @ (d.geom_xpos[mark] - d.geom_xpos[g])
        mr, mg, mb, ma = (float(v) for v in m.geom_rgba[mark])
        mark_d = 2 * float(m.geom_size[mark][0])
        entities.append(
            SceneEntity(
                timestamp=_timestamp(0),
                frame_id=name,
                id=name,
                frame_locked=True,
                metadata=[KeyValuePair(key="geom", value=name)],
                triangles=[
                    TriangleListPrimitive(
                        pose=Pose(position=Vector3(), orientation=Quaternion(w=1.0)),
                        points=[Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in points],
                        color=Color(r=r, g=gr, b=b, a=a),
                        indices=[int(i) for i in tris.reshape(-1)],
                    )
                ],
                spheres=[
                    SpherePrimitive(
                        pose=Pose(
                            position=Vector3(x=mark_pos[0], y=mark_pos[1], z=mark_pos[2]),
                            orientation=Quaternion(w=1.0),
                        ),
                        size=Vector3(x=mark_d, y=mark_d, z=mark_d),
                        color=Color(r=mr, g=mg, b=mb, a=ma),
                    )
                ],
            )
        )
    return SceneUpdate(entities=entities)


def _line_scene(entity_id: str, ns: int, points, strip: bool, thickness: float, rgba):
    """A SceneUpdate of one world-frame line entity (a strip, or a list of segments)."""
    from foxglove.messages import (
        Color,
        LinePrimitive,
        LinePrimitiveLineType,
        Point3,
        Pose,
        Quaternion,
        SceneEntity,
        SceneUpdate,
        Vector3,
    )

    r, g, b, a = rgba
    line = LinePrimitive(
        type=LinePrimitiveLineType.LineStrip if strip else LinePrimitiveLineType.LineList,
        pose=Pose(position=Vector3(), orientation=Quaternion(w=1.0)),
        thickness=thickness,
        scale_invariant=True,
        points=[Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in points],
        color=Color(r=r, g=g, b=b, a=a),
    )
    entity = SceneEntity(timestamp=_timestamp(ns), frame_id="world", id=entity_id, lines=[line])
    return SceneUpdate(entities=[entity])


def _floor_scene(com, ns: int):
    """A floor grid of FLOOR_CELL squares, FLOOR_HALF either side of the centre of mass."""
    cx, cy = (round(float(c) / FLOOR_CELL) * FLOOR_CELL for c in com[:2])
    n = int(round(FLOOR_HALF / FLOOR_CELL))
    points = []
    for k in range(-n, n + 1):
        x, y = cx + k * FLOOR_CELL, cy + k * FLOOR_CELL
        points += [
            (x, cy - FLOOR_HALF, 0.0),
            (x, cy + FLOOR_HALF, 0.0),
            (cx - FLOOR_HALF, y, 0.0),
            (cx + FLOOR_HALF, y, 0.0),
        ]
    return _line_scene("floor", ns, points, False, 1.0, (0.55, 0.58, 0.62, 0.8))


def _path_scene(points, ns: int):
    """The centre of mass's path so far, as a line strip."""
    return _line_scene("com_path", ns, points, True, 3.0, (1.0, 0.75, 0.1, 1.0))


def _frame_transforms(robot, names, frame: Frame):
    from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Vector3

    d = frame.data
    stamp = _timestamp(frame.time_ns)
    out = []
    for name, g in zip(names, robot.hemisphere_geoms, strict=True):
        x, y, z = (float(v) for v in d.geom_xpos[g])
        qx, qy, qz, qw = _quat_xyzw(d.geom_xmat[g])
        out.append(
            FrameTransform(
                timestamp=stamp,
                parent_frame_id="world",
                child_frame_id=name,
                translation=Vector3(x=x, y=y, z=z),
                rotation=Quaternion(x=qx, y=qy, z=qz, w=qw),
            )
        )
    cx, cy, cz = (float(v) for v in d.subtree_com[0])
    out.append(
        FrameTransform(
            timestamp=stamp,
            parent_frame_id="world",
            child_frame_id="com",
            translation=Vector3(x=cx, y=cy, z=cz),
            rotation=Quaternion(w=1.0),
        )
    )
    return FrameTransforms(transforms=out)


def _period_messages(clip: Clip, end: PeriodEnd) -> tuple[dict, dict]:
    period_s = clip.config.period_s
    times = {"start_s": end.start_ns / 1e9, "end_s": end.end_ns / 1e9}
    reward = {
        "period": end.index,
        **times,
        "reward": end.reward,
        "velocity": end.reward / period_s,
        "sim_reward": end.sim_reward,
        "sim_velocity": end.sim_reward / period_s,
        "com": [float(v) for v in end.com],
        "sim_com": [float(v) for v in end.sim_com],
        "source": clip.source,
    }
    modules = []
    for i, m in enumerate(clip.morph.modules):
        a = int(end.action[i])
        q = None
        if end.q is not None:
            q = {name: float(v) for name, v in zip(ACTION_NAMES, end.q[i], strict=True)}
        modules.append(
            {"index": i, "name": m.name, "action": a, "action_name": ACTION_NAMES[a], "q": q}
        )
    return reward, {"period": end.index, **times, "modules": modules}


def recording_metadata(clip: Clip, fps: float) -> dict[str, str]:
    robot = clip.robot
    return {
        "robot": clip.morph.name,
        "morphology": json.dumps(clip.morph.to_dict()),
        "physics": clip.physics,
        "timestep_s": f"{robot.preset.timestep:g}",
        "period_s": f"{clip.config.period_s:g}",
        "settle_s": f"{clip.config.settle_s:g}",
        "reward": clip.config.reward,
        "periods": str(clip.n_periods),
        "source": clip.source,
        "trial": "" if clip.trial is None else str(clip.trial),
        "run": "" if clip.run_path is None else str(clip.run_path),
        "fps": f"{fps:g}",
        "modules": ",".join(m.name for m in clip.morph.modules),
        "time": "log time = simulated ns since the simulation began; settle_s, then the periods",
    }


def write_mcap(clip: Clip, path, fps: float = 30.0, progress=None) -> int:
    """Write the clip's playback as an MCAP file (refuses to overwrite); returns the frame count.

    progress, if given, is called with the period index after each period.
    """
    import foxglove
    from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel


    check_fps(clip, fps)
    robot = clip.robot
    names = hemisphere_names(robot)
    ctx = foxglove.Context()
    n_frames = 0
    path_points: list[np.ndarray] = []
    path_dt = PATH_DT
    last_path_ns = -(10**18)
    with foxglove.open_mcap(Path(path), context=ctx) as writer:
        scene = SceneUpdateChannel("/robot", context=ctx)
        tf = FrameTransformsChannel("/tf", context=ctx)
        floor = SceneUpdateChannel("/floor", context=ctx)
        com_path = SceneUpdateChannel("/com_path", context=ctx)
        reward_ch = foxglove.Channel("/reward", schema=REWARD_SCHEMA, context=ctx)
        modules_ch = foxglove.Channel("/modules", schema=MODULES_SCHEMA, context=ctx)
        writer.write_metadata(
            "mjx_atron", dict(recording_metadata(clip, fps), version=__version__)
        )
        scene.log(robot_scene(robot), log_time=0)
        for event in playback(clip, fps, include_settle=True):
            if isinstance(event, Frame):
                tf.log(_frame_transforms(robot, names, event), log_time=event.time_ns)
                com = event.data.subtree_com[0].copy()
                if event.index == 0:
                    floor.log(_floor_scene(com, 0), log_time=0)
                if event.time_ns - last_path_ns >= path_dt * 1e9 - 1:
                    path_points.append(com)
                    last_path_ns = event.time_ns
                    if len(path_points) > PATH_POINTS:
                        path_points = path_points[::2]
                        path_dt *= 2
                n_frames += 1
            else:
                reward, modules = _period_messages(clip, event)
                reward_ch.log(reward, log_time=event.end_ns)
                modules_ch.log(modules, log_time=event.end_ns)
                end = event.sim_com
                com_path.log(_path_scene([*path_points, end], event.end_ns), log_time=event.end_ns)
                floor.log(_floor_scene(end, event.end_ns), log_time=event.end_ns)
                if progress is not None:
                    progress(event.index)
    return n_frames
