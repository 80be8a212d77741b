"""Analysis of recorded trials: preferred controllers, transitions, convergence, velocity, stats.

Pure numpy/scipy (no jax), so it runs on a laptop against a run folder's .npy files.

Definitions
-----------
Controller
    One action per *active* module, in module order, written with the letters S (0 HomeStop),
    R (1 RightRotate), L (2 LeftRotate), e.g. "SRL". Its integer *code* is the base-3 number
    whose digits are the actions, the first active module the most significant digit:
    "SRL" -> 0*9 + 1*3 + 2 = 5. Codes therefore sort like the strings, and a code does not depend
    on the number of modules written (leading S's are leading zeros).
Preferred controller
    At period t, each active module's argmax of q[t] (Q after that period's update); ties go to
    the lowest action index (np.argmax), so it is deterministic.
Blip censoring (``censor_blips``)
    Split the sequence into runs of equal values. The first run is always kept. Every later run
    lasting <= max_blip periods is a blip: it is replaced by the value in force before it (the
    censored value of the preceding run), so it is absorbed into the preceding run; runs that then
    have equal values merge. Equivalently: the censored value at t is the value of the latest run
    that started at or before t and is longer than max_blip (or the first run). A blip at the very
    end of a trial is censored too (it did not last long enough to count). Examples, max_blip=2:
    AAABAA -> AAAAAA; AAABBBB -> AAABBBB (A->B where B starts); AABCCCC -> AAACCCC (one
    transition A->C, where C starts, of the size between A and C). Censoring is idempotent.
Transition
    A change of the censored preferred controller between periods t-1 and t, reported at period t
    with its size: the number of modules whose action differs (Hamming distance of the digits).
Convergence (``first_entry_convergence``, the paper's: its sections 3.1-3.3)
    The first period at which the censored preferred controller enters the optimal set in a run
    of periods inside it (moves within the set allowed) that lasts at least ``hold`` periods
    (HOLD_PERIODS = 10 by default); -1 if there is none. Later fallbacks out of the set are
    allowed and counted: each later run outside the set (after censoring, so each lasted more
    than max_blip periods) is one fallback. An entry fewer than ``hold`` periods before the end
    of the trial does not count: it cannot be told from a blip.
Convergence at the end (``convergence_period``, the stricter rule)
    The first period from which the censored preferred controller is in the optimal set for the
    rest of the trial (moves within the optimal set are allowed); -1 if the censored controller
    is not in the optimal set at the end. Because censoring uses controller runs, leaving the set
    for <= max_blip periods (through any controllers, each of them a blip) does not count. A
    trial converged by the first rule that fell back out of the set at the end is not converged
    by this one; one that entered the set in its last ``hold`` periods is converged only by this.
Convergence time
    ``(period + 1) * period_s``: the time at the end of the convergence period (NaN if -1).
Transitions before convergence (``transitions_before_convergence``, the paper's Table 1)
    The transitions at periods <= the convergence period (so the transition into the optimal set
    counts), per trial, by either rule (``rule``: AT_END by default, or FIRST_ENTRY); by default
    only converged trials are counted.
Executed controller (``executed_codes``)
    The controller the modules actually ran in period t (the recorded actions, exploration
    included), as a code like the preferred one.
Held velocity (``held_velocity``)
    A check of a landscape against the trials: per executed controller, the mean of
    reward / period_s over the periods that were at least the ``min_held``-th consecutive period
    of that controller in a trial (a run of equal executed codes; period 1 is the first after a
    change). It is what the robot achieved holding the controller from wherever its history had
    brought it, where a landscape runs each controller from the settled spawn pose.
Window mean velocity (``window_mean_velocity``, the paper's Fig. 4)
    Mean of reward / period_s over the periods whose END time (t + 1) * period_s lies in
    (start_min * 60, end_min * 60]; in m/s when reward is in metres.
Statistics
    ``welch``: Welch's unequal-variance t test (scipy), two-sided P; ``welch_manual`` the same by
    the Welch-Satterthwaite formula. ``label_permutation_p``: a permutation test that two samples
    of labels share one distribution. ``bootstrap_ci``: percentile bootstrap (scipy.stats.bootstrap
    with method="percentile" by default; "BCa" or "basic" on request).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable

import numpy as np
from scipy import stats

from mjx_atron.core.defaults import PERIOD_S
from mjx_atron.sim.actions import ACTION_LETTERS as LETTERS
from mjx_atron.sim.actions import (
    N_ACTIONS,
    code_to_letters,
    codes_to_digits,
    digits_to_codes,
    letters_to_code,
)

# the two convergence rules (the module's docstring defines them)
FIRST_ENTRY = "first_entry"  # the paper's: first entry held HOLD_PERIODS, fallbacks allowed
AT_END = "at_end"  # the stricter: in the set from that period to the end of the trial
CONVERGENCE_RULES = (FIRST_ENTRY, AT_END)
HOLD_PERIODS = 10  # periods a first entry must be held to count as the paper's convergence

__all__ = [
    "LETTERS",
    "PERIOD_S",
    "active_indices",
    "bootstrap_ci",
    "censor_blips",
    "code_to_letters",
    "codes_to_digits",
    "controller_codes",
    "AT_END",
    "CONVERGENCE_RULES",
    "FIRST_ENTRY",
    "HOLD_PERIODS",
    "convergence_period",
    "first_entry_convergence",
    "convergence_time_s",
    "hamming",
    "label_permutation_p",
    "letters_to_code",
    "optimal_codes",
    "summarize_trials",
    "transitions",
    "transitions_before_convergence",
    "welch",
    "welch_manual",
    "window_mean_velocity",
]


# -- controllers and codes ------------------------------------------------------------------------


def active_indices(active, n_modules: int) -> np.ndarray:
    """Indices of the active modules from a bool mask, an index list, or None (all modules)."""
    if active is None:
        return np.arange(n_modules)
    a = np.asarray(active)
    if a.dtype == bool:
        if a.shape != (n_modules,):
            raise ValueError(f"active mask has shape {a.shape}, expected ({n_modules},)")
        return np.flatnonzero(a)
    a = a.astype(int).ravel()
    if a.size and (a.min() < 0 or a.max() >= n_modules):
        raise ValueError(f"active indices {a.tolist()} out of range for {n_modules} modules")
    return a










def hamming(a, b, n_active: int) -> np.ndarray:
    """Number of modules whose action differs between controller codes a and b (broadcast)."""
    return (codes_to_digits(a, n_active) != codes_to_digits(b, n_active)).sum(axis=-1)


def controller_codes(q, active=None, letters: bool = False) -> np.ndarray:
    """Preferred controller per period: codes (..., periods) from q (..., periods, modules, 3)."""
    q = np.asarray(q)
    if q.ndim < 3 or q.shape[-1] != N_ACTIONS:
        raise ValueError(f"q must be (..., periods, modules, 3), got shape {q.shape}")
    idx = active_indices(active, q.shape[-2])
    prefer = np.argmax(q[..., idx, :], axis=-1)  # ties: lowest index
    codes = digits_to_codes(prefer) if idx.size else np.zeros(prefer.shape[:-1], np.int64)
    return code_to_letters(codes, idx.size) if letters else codes


def executed_codes(action, active=None) -> np.ndarray:
    """Executed controller per period: codes (..., periods) from action (..., periods, modules)."""
    action = np.asarray(action)
    if action.ndim < 2:
        raise ValueError(f"action must be (..., periods, modules), got shape {action.shape}")
    idx = active_indices(active, action.shape[-1])
    return digits_to_codes(action[..., idx])


def optimal_codes(optimal_set: Iterable, n_active: int | None = None) -> np.ndarray:
    """Sorted unique codes of an optimal set given as letter strings and/or integer codes."""
    out = []
    for c in optimal_set:
        if isinstance(c, str):
            if n_active is not None and len(c) != n_active:
                raise ValueError(f"controller {c!r} has {len(c)} letters, not {n_active}")
            out.append(letters_to_code(c))
        else:
            out.append(int(c))
    return np.unique(np.asarray(out, dtype=np.int64))


# -- censoring, transitions, convergence ----------------------------------------------------------


def _runs(seq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    starts = np.concatenate([[0], np.flatnonzero(seq[1:] != seq[:-1]) + 1])
    lengths = np.diff(np.concatenate([starts, [seq.size]]))
    return starts, lengths


def _censor_1d(seq: np.ndarray, max_blip: int) -> np.ndarray:
    if seq.size == 0 or max_blip <= 0:
        return seq.copy()
    starts, lengths = _runs(seq)
    keep = lengths > max_blip
    keep[0] = True
    source = np.maximum.accumulate(np.where(keep, np.arange(keep.size), 0))
    return np.repeat(seq[starts[source]], lengths)


def censor_blips(seq, max_blip: int = 2) -> np.ndarray:
    """Absorb each later run of <= max_blip periods into the run before it (along the last axis)."""
    if max_blip < 0:
        raise ValueError(f"max_blip must be >= 0, not {max_blip}")
    seq = np.asarray(seq)
    if seq.ndim <= 1:
        return _censor_1d(seq.reshape(-1), max_blip).reshape(seq.shape)
    flat = seq.reshape(-1, seq.shape[-1])
    return np.stack([_censor_1d(row, max_blip) for row in flat]).reshape(seq.shape)


def transitions(seq_codes, n_active: int, max_blip: int = 2) -> list[tuple[int, int, int, int]]:
    """(period, from, to, n_modules_changed) for each change of the censored 1-D code sequence."""
    c = censor_blips(np.asarray(seq_codes, dtype=np.int64).reshape(-1), max_blip)
    at = np.flatnonzero(c[1:] != c[:-1]) + 1
    sizes = hamming(c[at - 1], c[at], n_active)
    return [
        (int(t), int(a), int(b), int(k))
        for t, a, b, k in zip(at, c[at - 1], c[at], sizes, strict=True)
    ]


def _convergence_1d(censored: np.ndarray, opt: np.ndarray) -> int:
    if censored.size == 0:
        return -1
    inside = np.isin(censored, opt)
    if not inside[-1]:
        return -1
    outside = np.flatnonzero(~inside)
    return int(outside[-1] + 1) if outside.size else 0


def convergence_period(seq_codes, optimal_set, max_blip: int = 2):
    """First period from which the censored controller stays in the optimal set; -1 if never."""
    opt = optimal_codes(optimal_set)
    c = censor_blips(np.asarray(seq_codes, dtype=np.int64), max_blip)
    if c.ndim <= 1:
        return _convergence_1d(c.reshape(-1), opt)
    flat = c.reshape(-1, c.shape[-1])
    return np.array([_convergence_1d(row, opt) for row in flat]).reshape(c.shape[:-1])


def _first_entry_1d(censored: np.ndarray, opt: np.ndarray, hold: int) -> tuple[int, int]:
    inside = np.isin(censored, opt)
    # runs of consecutive periods inside the set: (start, length)
    edges = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    for start, end in zip(starts, ends, strict=True):
        if end - start >= hold:  # (an entry too late to be held `hold` periods does not count)
            later = inside[start:]
            # fallbacks: runs outside the set after the entry
            out = np.diff(np.concatenate([[0], (~later).astype(np.int8)]))
            return int(start), int((out == 1).sum())
    return -1, 0


def first_entry_convergence(seq_codes, optimal_set, hold: int = HOLD_PERIODS, max_blip: int = 2):
    """The paper's convergence (its sections 3.1-3.3; the module's docstring): the first period
    at which the censored controller (runs of up to max_blip periods absorbed) enters the optimal
    set in a stay of at least `hold` periods, and the fallbacks out of the set after it.

    Returns (period, fallbacks), ints for one trial or arrays over the leading axes; period -1
    (and 0 fallbacks) where no entry is held `hold` periods, an entry fewer than `hold` periods
    before the end included.
    """
    if hold < 1:
        raise ValueError(f"hold must be >= 1 period, not {hold}")
    opt = optimal_codes(optimal_set)
    c = censor_blips(np.asarray(seq_codes, dtype=np.int64), max_blip)
    if c.ndim <= 1:
        return _first_entry_1d(c.reshape(-1), opt, hold)
    flat = c.reshape(-1, c.shape[-1])
    out = np.array([_first_entry_1d(row, opt, hold) for row in flat]).reshape(*c.shape[:-1], 2)
    return out[..., 0], out[..., 1]


def convergence_time_s(period, period_s: float = PERIOD_S):
    """Seconds at the end of the convergence period, (period + 1) * period_s; NaN where -1."""
    p = np.asarray(period)
    t = np.where(p >= 0, (p + 1.0) * period_s, np.nan)
    return float(t) if t.ndim == 0 else t


def transitions_before_convergence(
    seq_codes,
    n_active: int,
    optimal_set,
    max_blip: int = 2,
    converged_only: bool = True,
    start: int = 0,
    rule: str = AT_END,
    hold: int = HOLD_PERIODS,
) -> dict:
    """Table 1 over trials (trials, periods): transitions per trial and fractions by size.

    Counts the transitions at periods <= each trial's convergence period, by `rule` (AT_END, or
    FIRST_ENTRY with entries held `hold` periods: see the module's docstring). With converged_only,
    trials that never converge are left out; otherwise all their transitions count. Periods
    before ``start`` (e.g. the initial phase) are dropped first. Returns a dict: n_trials,
    n_converged, n_counted, per_trial (transitions of each counted trial), mean, sd (ddof=1),
    n_transitions, size_counts {k: count} and fractions {k: share} for k = 1..n_active.
    """
    if rule not in CONVERGENCE_RULES:
        raise ValueError(f"rule must be one of {', '.join(CONVERGENCE_RULES)}, not {rule!r}")
    if hold < 1:
        raise ValueError(f"hold must be >= 1 period, not {hold}")
    codes = np.asarray(seq_codes, dtype=np.int64)
    codes = codes.reshape(-1, codes.shape[-1])[:, start:]
    opt = optimal_codes(optimal_set, n_active)
    per_trial, sizes, n_converged = [], [], 0
    for row in codes:
        censored = censor_blips(row, max_blip)
        if rule == FIRST_ENTRY:
            conv = _first_entry_1d(censored, opt, hold)[0]
        else:
            conv = _convergence_1d(censored, opt)
        n_converged += conv >= 0
        if conv < 0 and converged_only:
            continue
        tr = [x for x in transitions(row, n_active, max_blip) if conv < 0 or x[0] <= conv]
        per_trial.append(len(tr))
        sizes.extend(x[3] for x in tr)
    per_trial = np.asarray(per_trial, dtype=np.int64)
    sizes = np.asarray(sizes, dtype=np.int64)
    total = int(sizes.size)
    counts = {k: int((sizes == k).sum()) for k in range(1, n_active + 1)}
    return {
        "n_trials": int(codes.shape[0]),
        "n_converged": int(n_converged),
        "n_counted": int(per_trial.size),
        "per_trial": per_trial,
        "mean": float(per_trial.mean()) if per_trial.size else float("nan"),
        "sd": float(per_trial.std(ddof=1)) if per_trial.size > 1 else float("nan"),
        "n_transitions": total,
        "size_counts": counts,
        "fractions": {k: (v / total if total else float("nan")) for k, v in counts.items()},
    }


# -- velocity -------------------------------------------------------------------------------------


def window_mean_velocity(reward, period_s: float, start_min: float, end_min: float):
    """Mean velocity (reward / period_s) over periods whose end time lies in (start, end] min."""
    reward = np.asarray(reward, dtype=np.float64)
    n = reward.shape[-1]
    end_s = (np.arange(n) + 1.0) * period_s
    lo, hi = start_min * 60.0, end_min * 60.0
    inside = (end_s > lo) & (end_s <= hi)
    if not inside.any():
        raise ValueError(f"no period ends in ({lo:g}, {hi:g}] s; the trial has {n} periods")
    if hi >= (n + 1) * period_s:
        raise ValueError(f"window ends at {hi:g} s but the recording ends at {n * period_s:g} s")
    return reward[..., inside].mean(axis=-1) / period_s


def run_position(codes) -> np.ndarray:
    """For each period, its 1-based position in the run of equal codes it belongs to (last axis)."""
    codes = np.asarray(codes)
    flat = codes.reshape(-1, codes.shape[-1]) if codes.ndim else codes.reshape(1, 1)
    out = np.zeros(flat.shape, dtype=np.int64)
    for i, row in enumerate(flat):
        starts, lengths = _runs(row)
        out[i] = np.arange(row.size) - np.repeat(starts, lengths) + 1
    return out.reshape(codes.shape)


def _codes_and_reward(codes, reward) -> tuple[np.ndarray, np.ndarray]:
    """(trials, periods) int64 codes and float64 rewards of one trial or many, checked alike."""
    codes = np.atleast_2d(np.asarray(codes, dtype=np.int64))
    reward = np.atleast_2d(np.asarray(reward, dtype=np.float64))
    if codes.shape != reward.shape:
        raise ValueError(f"codes shape {codes.shape} does not match reward's {reward.shape}")
    return codes, reward


def held_velocity(codes, reward, period_s: float, min_held: int) -> dict:
    """Per executed controller held >= min_held periods: sample size and velocity (m/s).

    codes, reward: (trials, periods) or (periods,). Returns arrays sorted by code: code,
    n_periods (periods counted), n_trials (trials contributing), mean_velocity, std_velocity
    (ddof 0 over the counted periods).
    """
    if min_held < 1:
        raise ValueError(f"min_held must be >= 1, not {min_held}")
    codes, reward = _codes_and_reward(codes, reward)
    held = run_position(codes) >= min_held
    trial = np.broadcast_to(np.arange(codes.shape[0])[:, None], codes.shape)
    c, v, tr = codes[held], reward[held] / period_s, trial[held]
    uniq = np.unique(c)
    out = {k: [] for k in ("code", "n_periods", "n_trials", "mean_velocity", "std_velocity")}
    for u in uniq:
        m = c == u
        out["code"].append(u)
        out["n_periods"].append(int(m.sum()))
        out["n_trials"].append(np.unique(tr[m]).size)
        out["mean_velocity"].append(v[m].mean())
        out["std_velocity"].append(v[m].std())
    dtypes = (np.int64, np.int64, np.int64, np.float64, np.float64)
    return {k: np.asarray(x, dtype=d) for (k, x), d in zip(out.items(), dtypes, strict=True)}


def held_profile(codes, reward, period_s: float, max_position: int) -> dict:
    """Velocity of each executed controller by its position in its run (1 = first period after a
    change), positions >= max_position pooled into the last. codes, reward: (trials, periods).

    Returns code (K,), position (P,) = 1..max_position, n_periods (K, P) and mean_velocity
    (K, P; NaN where no period).
    """
    if max_position < 1:
        raise ValueError(f"max_position must be >= 1, not {max_position}")
    codes, reward = _codes_and_reward(codes, reward)
    pos = np.minimum(run_position(codes), max_position).ravel() - 1
    c, v = codes.ravel(), reward.ravel() / period_s
    uniq, k = np.unique(c, return_inverse=True)
    n = np.zeros((uniq.size, max_position), np.int64)
    total = np.zeros((uniq.size, max_position))
    np.add.at(n, (k, pos), 1)
    np.add.at(total, (k, pos), v)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, total / n, np.nan)
    return {
        "code": uniq,
        "position": np.arange(1, max_position + 1),
        "n_periods": n,
        "mean_velocity": mean,
    }


# -- statistics -----------------------------------------------------------------------------------


def welch(a, b) -> tuple[float, float, float]:
    """Welch's unequal-variance t test: (t, df, two-sided p) from scipy.stats.ttest_ind."""
    r = stats.ttest_ind(np.asarray(a, float), np.asarray(b, float), equal_var=False)
    return float(r.statistic), float(r.df), float(r.pvalue)


def welch_greater(a, b) -> float:
    """One-sided Welch P that a's mean exceeds b's (nan where a test cannot be made)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (identical or one-value samples: P is nan)
        return float(stats.ttest_ind(np.asarray(a, float), np.asarray(b, float), equal_var=False,
                                     alternative="greater").pvalue)  # fmt: skip


def label_permutation_p(a, b, n: int = 2000, seed: int = 0) -> float:
    """P that two samples of labels (e.g. the controllers two strategies' trials ended on) come
    from one distribution: a permutation test of the total variation distance between their
    label frequencies, n label shuffles from `seed`, P = (shuffles at least as far + 1) / (n + 1).
    """
    labels = np.asarray(list(a) + list(b))
    na = len(a)
    if na == 0 or na == len(labels):
        return float("nan")
    _, idx = np.unique(labels, return_inverse=True)
    k = int(idx.max()) + 1

    def distance(order: np.ndarray) -> float:
        fa = np.bincount(order[:na], minlength=k) / na
        fb = np.bincount(order[na:], minlength=k) / (len(order) - na)
        return float(np.abs(fa - fb).sum())

    observed = distance(idx)
    rng = np.random.default_rng(seed)
    hits = sum(distance(rng.permutation(idx)) >= observed - 1e-12 for _ in range(n))
    return (hits + 1) / (n + 1)


def welch_manual(a, b) -> tuple[float, float, float]:
    """Welch's t test by hand (Welch-Satterthwaite df): (t, df, two-sided p)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    t = (a.mean() - b.mean()) / np.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    p = 2.0 * stats.t.sf(abs(t), df)
    return float(t), float(df), float(p)


def bootstrap_ci(
    x,
    stat: Callable = np.mean,
    n: int = 10000,
    level: float = 0.95,
    seed: int = 0,
    method: str = "percentile",
) -> tuple[float, float]:
    """Bootstrap confidence interval (lo, hi) of stat(x): percentile by default, n resamples."""
    x = np.asarray(x, dtype=float)
    r = stats.bootstrap(
        (x,),
        stat,
        n_resamples=n,
        confidence_level=level,
        method=method,
        random_state=np.random.default_rng(seed),
    )
    return float(r.confidence_interval.low), float(r.confidence_interval.high)


# -- per-trial summary ----------------------------------------------------------------------------


def summarize_trials(
    q,
    reward,
    active,
    optimal_set,
    period_s: float = PERIOD_S,
    max_blip: int = 2,
    window_min: tuple[float, float] | None = None,
    start: int = 0,
) -> dict:
    """Per-trial arrays: convergence period/time, converged, transitions, window velocity.

    q (trials, periods, modules, 3) or one trial (periods, modules, 3); reward (trials, periods)
    or (periods,). Periods before ``start`` are ignored for controllers (periods stay absolute).
    window_min defaults to the last 10 minutes of the recording. Keys: codes (trials, periods),
    final_controller (letters), convergence_period (-1 if never), convergence_time_s (NaN if
    never), converged, n_transitions (whole trial after start), n_transitions_to_convergence
    (-1 if never), velocity (m/s over the window), window_min.
    """
    q = np.asarray(q)
    reward = np.asarray(reward)
    if q.ndim == 3:
        q, reward = q[None], reward[None]
    if reward.shape != q.shape[:2]:
        raise ValueError(f"reward shape {reward.shape} does not match q's {q.shape[:2]}")
    idx = active_indices(active, q.shape[-2])
    n_active = idx.size
    opt = optimal_codes(optimal_set, n_active)
    codes = controller_codes(q, idx)
    conv = np.full(codes.shape[0], -1, dtype=np.int64)
    n_tr = np.zeros(codes.shape[0], dtype=np.int64)
    n_tr_conv = np.full(codes.shape[0], -1, dtype=np.int64)
    for i, row in enumerate(codes[:, start:]):
        c = _convergence_1d(censor_blips(row, max_blip), opt)
        tr = transitions(row, n_active, max_blip)
        n_tr[i] = len(tr)
        if c >= 0:
            conv[i] = c + start
            n_tr_conv[i] = sum(1 for x in tr if x[0] <= c)
    if window_min is None:
        end = q.shape[1] * period_s / 60.0
        window_min = (end - 10.0, end)
    return {
        "codes": codes,
        "final_controller": code_to_letters(
            censor_blips(codes[:, start:], max_blip)[:, -1], n_active
        ),
        "convergence_period": conv,
        "convergence_time_s": convergence_time_s(conv, period_s),
        "converged": conv >= 0,
        "n_transitions": n_tr,
        "n_transitions_to_convergence": n_tr_conv,
        "velocity": window_mean_velocity(reward, period_s, *window_min),
        "window_min": tuple(float(w) for w in window_min),
    }
