"""The physical robots' reward path: the tracker's reward reaches one module and passes from
neighbour to neighbour (infrared, 10 Hz), so a module `hops` connections away hears it hops x
0.1 s late and starts its next period that much later; optionally the tracker is noisy.

A trial's path is per-module delays in physics steps and a noise size (metres a period). With
a delay the module's period runs late against the tracker's: for its first `delay` steps of a
tracker period it still executes its previous period's action, on the previous period's clock.
"""

from __future__ import annotations

from collections import deque

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron.core.pytree import dataclass

HOP_S = 0.1  # s a neighbour-to-neighbour message takes on the ATRON robots (10 Hz)


class RewardPathError(ValueError):
    """A reward path that does not fit its robot or period; the message is one line."""


@dataclass
class RewardPath:
    """A trial's reward path (traced: a sweep varies it per trial)."""

    delay: jax.Array  # (M,) int32 physics steps each module hears the reward late (< a period)
    noise_sd: jax.Array  # () float32 sd of the tracker's error, metres a period (0: exact)


def hop_counts(n_modules: int, connections, source: int) -> np.ndarray:
    """(M,) int: connections between module `source` and each module (breadth first over the
    connection graph); ValueError if a module cannot be reached.
    """
    neighbours = [[] for _ in range(n_modules)]
    for i, j in connections:
        neighbours[i].append(j)
        neighbours[j].append(i)
    hops = np.full(n_modules, -1, np.int64)
    hops[source] = 0
    todo = deque([source])
    while todo:
        i = todo.popleft()
        for j in neighbours[i]:
            if hops[j] < 0:
                hops[j] = hops[i] + 1
                todo.append(j)
    if (hops < 0).any():
        raise ValueError(f"module {int(np.argmax(hops < 0))} is not connected to module {source}")
    return hops


def check_reward_path(morph, receiver: str, hop_s: float, period_s: float) -> None:
    """RewardPathError (one line) unless module `receiver` (a name) of the robot can take the
    tracker's reward and its farthest module hears it, hop_s seconds a hop, within a period.
    """
    if receiver not in morph.names:
        raise RewardPathError(f"reward path: no module named {receiver!r} to receive the "
                              f"reward (the robot has {', '.join(morph.names)})")  # fmt: skip
    hops = hop_counts(morph.n_modules, morph.connections, morph.index(receiver))
    if hops.max() * hop_s >= period_s:
        far = morph.names[int(np.argmax(hops))]
        raise RewardPathError(f"reward path: module {far!r} is {hops.max()} hops from "
                              f"{receiver!r} and would hear the reward {hops.max() * hop_s:g} s "
                              f"late, not less than a {period_s:g} s period")  # fmt: skip


def reward_path(morph, receiver: str, hop_s: float, noise_sd: float, timestep: float
                ) -> RewardPath:  # fmt: skip
    """The host arrays of a robot's reward path: the tracker's reward reaches module `receiver`
    (a name) and each further connection adds hop_s seconds (check_reward_path: within a period).
    """
    hops = hop_counts(morph.n_modules, morph.connections, morph.index(receiver))
    return RewardPath(np.round(hops * hop_s / timestep).astype(np.int32), np.float32(noise_sd))


def period_clock(step: jax.Array, delay: jax.Array, period_steps: int):
    """Where each module is at step `step` of a tracker period when its own periods start
    `delay` ((M,) steps) late: (started (M,) bool, its period of this tracker period has begun;
    elapsed (M,) int32, steps since its current period began).
    """
    started = step >= delay
    return started, jnp.where(started, step - delay, step - delay + period_steps)
