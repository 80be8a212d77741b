"""Plain NumPy Algorithm 1, written the obvious way, to test the batched JAX learner against."""

from __future__ import annotations

import numpy as np

N_ACTIONS = 3


class ReferenceModule:
    """One module's learning controller, line by line as in the paper's Algorithm 1."""

    def __init__(self, alpha, epsilon, accelerate, init_order, q_init=None, active=True,
                 initial_phase="forced", reward_scale=1.0):  # fmt: skip
        """initial_phase "forced": every action once in init_order first; "untried": as the
        2008 code, an untried action's Q is +inf (chosen first, ties at random, exploration
        may fire) until its first reward. reward_scale: the factor on every reward learned from.
        """
        self.untried = initial_phase == "untried"
        self.reward_scale = np.float32(reward_scale)
        self.alpha = float(alpha)
        self.epsilon = float(epsilon)
        self.accelerate = bool(accelerate)
        self.init_order = list(init_order)
        self.active = bool(active)
        self.explicit_q = q_init is not None
        unset = float("inf") if self.untried and active else 0.0
        self.q0 = q_init if q_init is not None else [unset] * N_ACTIONS
        self.forget()

    def forget(self):
        """Start afresh, as a new module: initial Q, the initial phase ahead (a `reset` fault)."""
        self.q = [float(np.float32(v)) for v in self.q0]
        self.period = 0
        self.last_action = 0
        self.last_reward = None

    def in_initial_phase(self):
        return not self.explicit_q and not self.untried and self.period < N_ACTIONS

    def choose(self, explore_u, random_action, tie_u):
        if not self.active:
            return 0
        if self.in_initial_phase():
            return self.init_order[self.period]
        if self.accelerate and self.last_reward is not None and max(self.q) < self.last_reward:
            return self.last_action
        if explore_u < self.epsilon:
            return int(random_action)
        best = max(self.q)
        ties = [a for a in range(N_ACTIONS) if self.q[a] == best]
        return max(ties, key=lambda a: tie_u[a])

    def learn(self, action, reward, lost=False):
        if lost:  # the reward never reached the module (a `reward-lost` fault): nothing changes
            return
        reward = np.float32(reward) * self.reward_scale
        if self.active:
            if self.in_initial_phase() or self.q[action] == float("inf"):
                self.q[action] = float(np.float32(reward))
            else:
                # Q[A] += ALPHA (R - Q[A]) in float32 like the learner, written as a lerp so
                # that ALPHA = 1 gives exactly Q[A] = R.
                a, r, q = np.float32(self.alpha), np.float32(reward), np.float32(self.q[action])
                self.q[action] = float((np.float32(1) - a) * q + a * r)
        self.period += 1
        self.last_action = action
        self.last_reward = float(np.float32(reward))


def run_reference(rewards_for, n_periods, modules, draws, reset=None, lost=None):
    """Run modules for n_periods; rewards_for(period, actions) gives each period's global reward.

    draws = (explore (T, M), random_action (T, M), tie (T, M, 3)); reset, lost: optional (T, M)
    bool, the modules that forget before choosing in period t, and those that period t's reward
    does not reach. Returns actions (T, M), q (T, M, 3) after each update, rewards (T,).
    """
    explore, random_action, tie = draws
    shape = (n_periods, len(modules))
    reset = np.zeros(shape, bool) if reset is None else np.asarray(reset, bool)
    lost = np.zeros(shape, bool) if lost is None else np.asarray(lost, bool)
    actions = np.zeros(shape, np.int64)
    qs = np.zeros((n_periods, len(modules), N_ACTIONS))
    rewards = np.zeros(n_periods)
    for t in range(n_periods):
        for m, r in zip(modules, reset[t], strict=True):
            if r:
                m.forget()
        act = [
            m.choose(explore[t, i], random_action[t, i], tie[t, i]) for i, m in enumerate(modules)
        ]
        r = float(rewards_for(t, act))
        for m, a, gone in zip(modules, act, lost[t], strict=True):
            m.learn(a, r, gone)
        actions[t] = act
        qs[t] = [m.q for m in modules]
        rewards[t] = r
    return actions, qs, rewards


def greedy_replay_mismatches(rewards, actions, alpha, accelerate, q_init=None, active=None):
    """Replay an epsilon = 0 trial from its recorded rewards and check every recorded action.

    With no exploration, Algorithm 1 is deterministic given the rewards, except for the initial
    phase's random order (read from the record) and exact ties (any tied action is accepted).
    Comparisons are made with a float32-sized tolerance, since the learner runs in float32.
    Returns a list of (period, module, recorded, allowed) for every action that breaks the rules.
    """
    rewards = np.asarray(rewards, np.float64)
    actions = np.asarray(actions)
    n_periods, n_modules = actions.shape
    active = np.ones(n_modules, bool) if active is None else np.asarray(active, bool)
    bad = []
    for i in range(n_modules):
        explicit = q_init is not None
        q = [float(v) for v in q_init[i]] if explicit else [0.0] * N_ACTIONS
        last_reward = None
        for t in range(n_periods):
            a = int(actions[t, i])
            if not active[i]:
                allowed = {0}
            elif not explicit and t < N_ACTIONS:
                allowed = set(range(N_ACTIONS)) - {int(x) for x in actions[:t, i]}
            else:
                # The learner runs in float32: comparisons closer than `tol` may go either way.
                tol = 1e-6 * max(1.0, abs(max(q)))
                allowed = {b for b in range(N_ACTIONS) if q[b] >= max(q) - tol}
                if accelerate and last_reward is not None and last_reward > max(q) - tol:
                    repeat = {int(actions[t - 1, i])}
                    allowed = repeat if last_reward > max(q) + tol else allowed | repeat
            if a not in allowed:
                bad.append((t, i, a, sorted(allowed)))
            r = float(np.float32(rewards[t]))
            if active[i]:
                if not explicit and t < N_ACTIONS:
                    q[a] = r
                else:
                    q[a] = float(
                        (np.float32(1) - np.float32(alpha)) * np.float32(q[a])
                        + np.float32(alpha) * np.float32(r)
                    )
            last_reward = r
    return bad


