"""The paper's Algorithm 1 for all modules at once: 3-entry Q, epsilon-greedy, EMA, acceleration."""

from __future__ import annotations

import zlib

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron.core import strategies
from mjx_atron.core.defaults import INITIAL_PHASES
from mjx_atron.core.fault_schedule import FaultSchedule
from mjx_atron.core.pytree import dataclass
from mjx_atron.core.reward_path import RewardPath
from mjx_atron.sim.actions import HOME_STOP, N_ACTIONS

INIT_PERIODS = N_ACTIONS  # the initial phase: every action once, in random order
# INITIAL_PHASES (defaults.py): the untried phase's sentinel is +inf here.


@dataclass
class LearnerParams:
    """What a sweep varies per trial (all arrays, so a sweep is a vmap)."""

    alpha: jax.Array  # () EMA smoothing factor
    epsilon: jax.Array  # () exploration probability (the paper's EPSILON)
    accelerate: jax.Array  # () bool, the acceleration heuristic
    q_init: jax.Array  # (M, 3) explicit initial Q, used where use_q_init
    use_q_init: jax.Array  # () bool: start from q_init and skip the initial phase
    untried: jax.Array  # () bool: the "untried" initial phase (INITIAL_PHASES), else "forced"
    reward_scale: jax.Array  # () factor on each reward learned from: 1 m a period, 1/period_s m/s
    active: jax.Array  # (M,) bool; disabled modules always HomeStop and never learn
    # Absent (None) in the paper's trials; where present, the program has them for every trial.
    faults: FaultSchedule | None = None  # the trial's module faults (faults.py)
    path: RewardPath | None = None  # the physical robots' reward path (reward_path.py)


@dataclass
class LearnerState:
    q: jax.Array  # (M, 3) action values
    action: jax.Array  # (M,) int32, the action of the last period
    reward: jax.Array  # () the last reward received (-inf before the first); (M,) each module's
    period: jax.Array  # () int32, periods completed
    init_order: jax.Array  # (M, 3) int32, each module's random order for the initial phase
    # Per-module clocks (None: every module started at period 0 and hears every reward, as in
    # the paper): the period each module's learner (re)started, pushed on by each lost reward.
    born: jax.Array | None = None  # (M,) int32


@dataclass
class Draws:
    """The random numbers one period's choice consumes, explicit so a reference can replay them."""

    explore: jax.Array  # (M,) uniform [0, 1): explore when < epsilon
    random_action: jax.Array  # (M,) int32 uniform in {0, 1, 2}
    tie: jax.Array  # (M, 3) uniform [0, 1): tie-break among equal Q by largest draw


def draw(key: jax.Array, n_modules: int) -> Draws:
    k1, k2, k3 = jax.random.split(key, 3)
    return Draws(
        explore=jax.random.uniform(k1, (n_modules,)),
        random_action=jax.random.randint(k2, (n_modules,), 0, N_ACTIONS, dtype=jnp.int32),
        tie=jax.random.uniform(k3, (n_modules, N_ACTIONS)),
    )


def initial_q(params: LearnerParams) -> jax.Array:
    """(M, 3) the Q a module starts from: q_init where use_q_init, else 0 (the forced initial
    phase sets each on its first reward) or, for an active module, +inf (the untried initial
    phase's sentinel).
    """
    unset = jnp.where(params.untried & params.active[:, None], jnp.inf, 0.0)
    return jnp.where(params.use_q_init, params.q_init, unset).astype(jnp.float32)


def init(key: jax.Array, params: LearnerParams, per_module: bool = False) -> LearnerState:
    """The learner before the first period; per_module: with a clock and a last reward for each
    module (what faults and carry-over need), else the paper's one clock and one reward.
    """
    n_modules = params.active.shape[0]
    keys = jax.random.split(key, n_modules)
    order = jax.vmap(lambda k: jax.random.permutation(k, N_ACTIONS))(keys).astype(jnp.int32)
    shape = (n_modules,) if per_module else ()
    return LearnerState(
        q=initial_q(params),
        action=jnp.zeros(n_modules, jnp.int32),
        reward=jnp.full(shape, -jnp.inf, jnp.float32),
        period=jnp.array(0, jnp.int32),
        init_order=order,
        born=jnp.zeros(n_modules, jnp.int32) if per_module else None,
    )


def age(state: LearnerState) -> jax.Array:
    """Periods learned since each module's learner started: () with one clock, else (M,)."""
    return state.period if state.born is None else state.period - state.born


def in_initial_phase(state: LearnerState, params: LearnerParams) -> jax.Array:
    """Whether the forced initial phase chooses this period's actions."""
    forced = jnp.logical_not(jnp.logical_or(params.use_q_init, params.untried))
    return jnp.logical_and(forced, age(state) < INIT_PERIODS)


def greedy(q: jax.Array, tie: jax.Array) -> jax.Array:
    """Argmax of each row of q, ties broken by the largest tie draw."""
    best = q == q.max(axis=-1, keepdims=True)
    return jnp.argmax(jnp.where(best, tie, -1.0), axis=-1).astype(jnp.int32)


def select(state: LearnerState, params: LearnerParams, draws: Draws) -> jax.Array:
    """The actions of the next period, (M,) int32."""
    step = jnp.minimum(age(state), INIT_PERIODS - 1)
    step = step[None, None] if state.born is None else step[:, None]
    init_action = jnp.take_along_axis(state.init_order, step, axis=1)[:, 0]
    explore = draws.explore < params.epsilon
    chosen = jnp.where(explore, draws.random_action, greedy(state.q, draws.tie))
    repeat = jnp.logical_and(params.accelerate, state.reward > state.q.max(axis=-1))
    action = jnp.where(repeat, state.action, chosen)
    action = jnp.where(in_initial_phase(state, params), init_action, action)
    return jnp.where(params.active, action, HOME_STOP).astype(jnp.int32)


def update(
    state: LearnerState, params: LearnerParams, action: jax.Array, reward: jax.Array,
    lost: jax.Array | None = None,
) -> LearnerState:
    """Learn from the reward of the period just executed with `action`. lost ((M,) bool, with
    per-module clocks only): modules the reward did not reach, whose learner stays as it was.
    """
    taken = jax.nn.one_hot(action, N_ACTIONS, dtype=bool)
    reward = jnp.asarray(reward, jnp.float32) * params.reward_scale
    # Q += ALPHA (R - Q), written as a lerp so that ALPHA = 1 gives exactly Q = R.
    ema = (1.0 - params.alpha) * state.q + params.alpha * reward
    initial = in_initial_phase(state, params)
    first = (initial if state.born is None else initial[:, None]) | jnp.isinf(state.q)
    new_value = jnp.where(first, reward, ema)
    learn = jnp.logical_and(taken, params.active[:, None])
    if lost is None:
        q = jnp.where(learn, new_value, state.q)
        return state.replace(
            q=q.astype(jnp.float32),
            action=action,
            reward=jnp.broadcast_to(jnp.asarray(reward, jnp.float32), state.reward.shape),
            period=state.period + 1,
        )
    q = jnp.where(learn & ~lost[:, None], new_value, state.q)
    return state.replace(
        q=q.astype(jnp.float32),
        action=jnp.where(lost, state.action, action),
        reward=jnp.where(lost, state.reward, jnp.asarray(reward, jnp.float32)),
        period=state.period + 1,
        born=state.born + lost.astype(jnp.int32),  # a lost period is not one of its own
    )


def forget(state: LearnerState, params: LearnerParams, reset: jax.Array) -> LearnerState:
    """The learner with the modules of `reset` ((M,) bool) started afresh at this period: Q at
    its initial value, the initial phase again (unless use_q_init), no last action or reward.
    Needs per-module clocks.
    """
    return state.replace(
        q=jnp.where(reset[:, None], initial_q(params), state.q),
        action=jnp.where(reset, HOME_STOP, state.action),
        reward=jnp.where(reset, -jnp.inf, state.reward),
        born=jnp.where(reset, state.period, state.born),
    )


def module_sources(names_a, names_b) -> np.ndarray:
    """(len(names_b),) int32: for each module of morphology B the index of the module of A with
    its name, -1 for a module A lacks (carry_over's `source`).
    """
    names_a = list(names_a)
    return np.array([names_a.index(n) if n in names_a else -1 for n in names_b], np.int32)


def carry_over(trained: LearnerState, source: jax.Array, fresh: LearnerState) -> LearnerState:
    """The learner of morphology B continuing from a trained learner of morphology A, module by
    module: source ((M_B,) int, module_sources) names the module of A each of B's continues,
    -1 for one new in B. A module B shares with A keeps its Q, last action and reward,
    initial-phase order and age; a new one is as in `fresh` (B's learner before its first
    period: Q initial, the initial phase ahead); A's others are dropped. The result has
    per-module clocks, at fresh's period. One trial (no batch axis); source may be traced.
    """
    source = jnp.asarray(source)
    kept = source >= 0
    at = jnp.maximum(source, 0)
    n_a, n_b = trained.q.shape[0], source.shape[0]
    pick = lambda a, b: jnp.where(kept.reshape((n_b,) + (1,) * (b.ndim - 1)), a[at], b)  # noqa: E731
    reward_a = jnp.broadcast_to(trained.reward, (n_a,))
    return fresh.replace(
        q=pick(trained.q, fresh.q),
        action=pick(trained.action, fresh.action),
        reward=pick(reward_a, jnp.broadcast_to(fresh.reward, (n_b,))),
        init_order=pick(trained.init_order, fresh.init_order),
        born=jnp.where(kept, fresh.period - jnp.broadcast_to(age(trained), (n_a,))[at],
                       fresh.period if fresh.born is None else fresh.born),
    )


def trial_key(seed: int, index: int, robot: str = "", cell: str = "") -> jax.Array:
    """A trial's random stream, from the recorded root seed and the trial's identity alone
    (robot, cell, index within the cell), never from its place in a batch.
    """
    key = jax.random.key(seed)
    for label in (robot, cell):
        key = jax.random.fold_in(key, np.uint32(zlib.crc32(label.encode())))
    return jax.random.fold_in(key, index)


def stack_params(params: list[LearnerParams]) -> LearnerParams:
    """One LearnerParams of a batch (leading axis: the trials) from one per trial."""
    return jax.tree.map(lambda *xs: jnp.asarray(np.stack(xs)), *params)


def strategy_params(
    strategy: str, alpha: float, epsilon: float, n_modules: int, active=None, q_init=None,
    faults: FaultSchedule | None = None, path: RewardPath | None = None,
    initial_phase: str = "forced", reward_scale: float = 1.0,
) -> LearnerParams:
    """Learner parameters of one trial (host arrays), as its strategy has them (strategies.py:
    `random` means EPSILON = 1 and no heuristic), with its faults and reward path if any, its
    initial phase (INITIAL_PHASES) and the factor on the rewards it learns from.
    """
    if initial_phase not in INITIAL_PHASES:
        raise ValueError(f"unknown initial phase {initial_phase!r}; choose from {INITIAL_PHASES}")
    rule = strategies.strategy(strategy)
    active = np.ones(n_modules, bool) if active is None else np.asarray(active, bool)
    q0 = np.zeros((n_modules, 3), np.float32) if q_init is None else np.asarray(q_init, np.float32)
    if q0.shape == (3,):
        q0 = np.tile(q0, (n_modules, 1))
    return LearnerParams(
        alpha=np.float32(alpha),
        epsilon=np.float32(strategies.epsilon_in_effect(strategy, epsilon)),
        accelerate=np.bool_(rule.accelerate),
        q_init=q0,
        use_q_init=np.bool_(q_init is not None),
        untried=np.bool_(initial_phase == "untried"),
        reward_scale=np.float32(reward_scale),
        active=active,
        faults=faults,
        path=path,
    )
