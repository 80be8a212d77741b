"""mjx_atron.analysis.stats on synthetic sequences with known answers, and scipy cross-checks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from mjx_atron.analysis import stats as an

A, B, C = 0, 1, 2


def seq(text):
    """A code sequence from letters, one letter a period: "AAB" -> [0, 0, 1]."""
    return np.array(["ABCDEFGH".index(ch) for ch in text])


def unseq(codes):
    return "".join("ABCDEFGH"[int(c)] for c in codes)


# -- codes ----------------------------------------------------------------------------------------


def test_letters_codes_roundtrip():
    assert an.letters_to_code("SRL") == 5
    assert an.letters_to_code("lss") == 18
    assert an.code_to_letters(5, 3) == "SRL"
    assert an.code_to_letters(0, 0) == ""
    for code in range(27):
        assert an.letters_to_code(an.code_to_letters(code, 3)) == code
    np.testing.assert_array_equal(an.code_to_letters(np.array([[5, 0]]), 3), [["SRL", "SSS"]])
    with pytest.raises(ValueError):
        an.letters_to_code("SXR")


def test_hamming():
    assert an.hamming(an.letters_to_code("SRL"), an.letters_to_code("SRL"), 3) == 0
    assert an.hamming(an.letters_to_code("SRL"), an.letters_to_code("LRL"), 3) == 1
    assert an.hamming(an.letters_to_code("SRLS"), an.letters_to_code("RLSL"), 4) == 4


def test_controller_codes_active_ties_and_shapes():
    q = np.zeros((2, 4, 3), np.float32)  # 2 periods, 4 modules
    q[0, 0] = [0, 1, 0]  # R
    q[0, 1] = [5, 5, 5]  # tie -> S
    q[0, 2] = [0, 1, 1]  # tie R/L -> R
    q[0, 3] = [0, 0, 2]  # L (disabled below)
    q[1, :, 2] = 1  # all L
    assert an.controller_codes(q).tolist() == [an.letters_to_code("RSRL"), 80]
    active = np.array([True, True, True, False])
    assert an.controller_codes(q, active, letters=True).tolist() == ["RSR", "LLL"]
    assert an.controller_codes(q, [0, 3], letters=True).tolist() == ["RL", "LL"]
    batch = np.stack([q, q[::-1]])
    assert an.controller_codes(batch, active).tolist() == [[10, 26], [26, 10]]
    with pytest.raises(ValueError):
        an.controller_codes(np.zeros((4, 3)))


# -- censoring ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "raw, censored",
    [
        ("AAABAA", "AAAAAA"),  # a blip that returns
        ("AAABBBB", "AAABBBB"),  # a real transition
        ("AABCCCC", "AAACCCC"),  # a blip on the way from A to C
        ("BAAAAA", "BAAAAA"),  # the first run is always kept
        ("AAAAB", "AAAAA"),  # a blip at the end
        ("AAABB", "AAAAA"),  # two periods at the end: still a blip
        ("AAABBB", "AAABBB"),  # three at the end: real
        ("AAAA", "AAAA"),
        ("ABABABAB", "AAAAAAAA"),  # alternating: all blips
        ("AABBAABBCCC", "AAAAAAAACCC"),
        ("AAABBCBBB", "AAAAAABBB"),  # a run of 2 is a blip even if B comes back
        ("", ""),
    ],
)
def test_censor_examples(raw, censored):
    assert unseq(an.censor_blips(seq(raw))) == censored


def test_censor_max_blip_and_batch():
    assert unseq(an.censor_blips(seq("AABAA"), max_blip=0)) == "AABAA"
    assert unseq(an.censor_blips(seq("AAABBBAA"), max_blip=3)) == "AAAAAAAA"
    batch = np.stack([seq("AAABAA"), seq("AABCCC")])
    out = an.censor_blips(batch)
    assert [unseq(r) for r in out] == ["AAAAAA", "AAACCC"]
    with pytest.raises(ValueError):
        an.censor_blips(seq("AB"), max_blip=-1)


def test_transitions_sizes():
    s = an.letters_to_code
    codes = [s("SSS")] * 4 + [s("SRS")] + [s("LRL")] * 5 + [s("LLL")] * 3
    # SRS is a one-period blip: the transition SSS -> LRL is where LRL starts, size 3.
    assert an.transitions(codes, 3) == [
        (5, s("SSS"), s("LRL"), 3),
        (10, s("LRL"), s("LLL"), 1),
    ]
    assert an.transitions(codes, 3, max_blip=0)[0] == (4, s("SSS"), s("SRS"), 1)
    assert an.transitions([7, 7, 7], 2) == []


# -- convergence ----------------------------------------------------------------------------------


def test_convergence_cases():
    opt = [C]
    assert an.convergence_period(seq("AAACCCCBBBCCCC"), opt) == 10  # left for 3: later entry
    assert an.convergence_period(seq("AAACCCCBBCCCC"), opt) == 3  # left for 2: censored
    assert an.convergence_period(seq("AAACCCCBDCCCC"), opt) == 3  # 2 periods, 2 controllers
    assert an.convergence_period(seq("AAACCCDDDD"), [C, 3]) == 3  # moves within the set
    assert an.convergence_period(seq("AAACCCCBBB"), opt) == -1  # leaves at the end
    assert an.convergence_period(seq("AAACCCCBB"), opt) == 3  # the trailing blip is censored
    assert an.convergence_period(seq("CCCC"), opt) == 0
    assert an.convergence_period(seq("AAAA"), opt) == -1
    assert an.convergence_period(seq("AAAACC"), opt) == -1  # entered only for a blip
    assert an.convergence_period(seq("AAAACC"), opt, max_blip=1) == 4
    assert an.convergence_period(seq(""), opt) == -1
    batch = np.stack([seq("AAACCC"), seq("AAAAAA")])
    np.testing.assert_array_equal(an.convergence_period(batch, opt), [3, -1])


def test_convergence_with_letter_set_and_time():
    s = an.letters_to_code
    codes = [s("SS")] * 5 + [s("RL")] * 5
    assert an.convergence_period(codes, {"RL", "LR"}) == 5
    assert an.convergence_time_s(5) == 42.0
    assert np.isnan(an.convergence_time_s(-1))
    np.testing.assert_array_equal(an.convergence_time_s(np.array([0, 9]), 2.0), [2.0, 20.0])


def test_transitions_before_convergence_table1():
    s = an.letters_to_code
    opt = {"LLLL"}
    t1 = [s("SSSS")] * 3 + [s("RSSS")] * 3 + [s("LLLL")] * 6  # sizes 1, 4; converges at 6
    t2 = [s("SSSS")] * 3 + [s("RRSS")] * 3 + [s("LLSS")] * 3 + [s("LLLL")] * 3  # 2, 2, 2
    t3 = [s("LLLL")] * 12  # converged at 0, no transitions
    t4 = [s("SSSS")] * 4 + [s("RRRS")] * 8  # never converges: one transition of size 3
    t5 = [s("SSSS")] * 3 + [s("LLLL")] * 3 + [s("SLLL")] * 3 + [s("LLLL")] * 3  # 4, 1, 1
    codes = np.array([t1, t2, t3, t5, t4])
    r = an.transitions_before_convergence(codes, 4, opt)
    assert r["n_trials"] == 5 and r["n_converged"] == 4 and r["n_counted"] == 4
    np.testing.assert_array_equal(r["per_trial"], [2, 3, 0, 3])
    assert r["mean"] == pytest.approx(2.0)
    assert r["sd"] == pytest.approx(np.std([2, 3, 0, 3], ddof=1))
    assert r["n_transitions"] == 8
    assert r["size_counts"] == {1: 3, 2: 3, 3: 0, 4: 2}
    assert r["fractions"] == pytest.approx({1: 3 / 8, 2: 3 / 8, 3: 0.0, 4: 2 / 8})
    everything = an.transitions_before_convergence(codes, 4, opt, converged_only=False)
    assert everything["n_counted"] == 5 and everything["size_counts"][3] == 1
    # start drops the first periods: t1 then starts in RSSS (one transition to LLLL).
    later = an.transitions_before_convergence(codes[:1], 4, opt, start=3)
    np.testing.assert_array_equal(later["per_trial"], [1])
    assert later["size_counts"][4] == 1
    empty = an.transitions_before_convergence(codes[4:], 4, opt)
    assert empty["n_counted"] == 0 and np.isnan(empty["mean"]) and np.isnan(empty["fractions"][1])


# -- velocity -------------------------------------------------------------------------------------


def test_window_mean_velocity():
    period_s = 7.0
    n = 515  # ends at 3605 s
    reward = np.tile(np.arange(n, dtype=float), (2, 1))
    reward[1] *= 2
    end = (np.arange(n) + 1) * period_s
    inside = (end > 3000) & (end <= 3600)
    assert inside.sum() == 86 and np.flatnonzero(inside)[0] == 428
    v = an.window_mean_velocity(reward, period_s, 50, 60)
    np.testing.assert_allclose(v, [reward[0, inside].mean() / 7, reward[1, inside].mean() / 7])
    # An end time exactly on the window's start is out, one on its end is in.
    r = np.array([1.0, 2.0, 4.0, 8.0])  # periods end at 60, 120, 180, 240 s
    assert an.window_mean_velocity(r, 60.0, 1, 3) == pytest.approx((2 + 4) / 2 / 60)
    with pytest.raises(ValueError):
        an.window_mean_velocity(r, 60.0, 10, 20)  # no period in the window
    with pytest.raises(ValueError):
        an.window_mean_velocity(r, 60.0, 2, 6)  # the recording stops short of the window


# -- statistics -----------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_welch_against_scipy_and_formula(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(0.0, 1.0, 12 + seed)
    b = rng.normal(0.5, 3.0, 30 - seed)
    t, df, p = an.welch(a, b)
    ref = stats.ttest_ind(a, b, equal_var=False)
    np.testing.assert_allclose([t, p], [ref.statistic, ref.pvalue], rtol=1e-12)
    np.testing.assert_allclose([t, df, p], an.welch_manual(a, b), rtol=1e-10)
    assert 0 < p < 1 and min(a.size, b.size) - 1 <= df <= a.size + b.size - 2
    # one-sided: half the two-sided P on the side of the difference, the rest on the other
    greater, less = an.welch_greater(a, b), an.welch_greater(b, a)
    assert greater == pytest.approx(p / 2 if t > 0 else 1 - p / 2, rel=1e-10)
    assert greater + less == pytest.approx(1.0, rel=1e-12)


def test_bootstrap_ci_contains_mean_and_shrinks():
    rng = np.random.default_rng(1)
    small, large = rng.normal(2.0, 1.0, 20), rng.normal(2.0, 1.0, 2000)
    lo, hi = an.bootstrap_ci(small, n=2000)
    assert lo < small.mean() < hi
    lo2, hi2 = an.bootstrap_ci(large, n=2000)
    assert lo2 < large.mean() < hi2
    assert hi2 - lo2 < (hi - lo) / 4
    assert an.bootstrap_ci(small, n=2000) == (lo, hi)  # seeded
    lo3, hi3 = an.bootstrap_ci(small, stat=np.median, n=2000, level=0.5, method="BCa")
    assert lo3 <= np.median(small) <= hi3 and hi3 - lo3 < hi - lo


# -- summary --------------------------------------------------------------------------------------


def q_for(letters_per_period, n_modules):
    """Q (periods, modules, 3) whose argmax spells the given controllers (all modules active)."""
    q = np.zeros((len(letters_per_period), n_modules, 3), np.float32)
    for t, word in enumerate(letters_per_period):
        for m, ch in enumerate(word):
            q[t, m, "SRL".index(ch)] = 1.0
    return q


def test_summarize_trials():
    period_s = 7.0
    n = 100
    t1 = ["SSS"] * 10 + ["RSS"] * 10 + ["RLS"] * (n - 20)  # converges at 10
    t2 = ["SSS"] * n  # never
    q = np.stack([q_for(t1, 3), q_for(t2, 3)])
    q = np.concatenate([q, np.ones((2, n, 1, 3), np.float32)], axis=2)  # a disabled 4th module
    active = np.array([True, True, True, False])
    reward = np.stack([np.full(n, 0.7), np.full(n, 0.07)])
    s = an.summarize_trials(q, reward, active, {"RSS", "RLS"}, period_s)
    np.testing.assert_array_equal(s["convergence_period"], [10, -1])
    np.testing.assert_array_equal(s["converged"], [True, False])
    assert s["convergence_time_s"][0] == 77.0 and np.isnan(s["convergence_time_s"][1])
    np.testing.assert_array_equal(s["n_transitions"], [2, 0])
    np.testing.assert_array_equal(s["n_transitions_to_convergence"], [1, -1])
    np.testing.assert_allclose(s["velocity"], [0.1, 0.01])
    assert s["final_controller"].tolist() == ["RLS", "SSS"]
    assert s["window_min"] == pytest.approx((n * period_s / 60 - 10, n * period_s / 60))
    one = an.summarize_trials(q[0], reward[0], active, {"RSS", "RLS"}, period_s, start=12)
    np.testing.assert_array_equal(one["convergence_period"], [12])
    with pytest.raises(ValueError):
        an.summarize_trials(q, reward, active, {"RS"}, period_s)  # wrong controller length


# -- properties -----------------------------------------------------------------------------------

sequences = st.lists(st.integers(0, 3), max_size=40).map(np.array)


@settings(max_examples=200, deadline=None)
@given(sequences, st.integers(0, 4))
def test_censoring_idempotent_and_runs_long(s, max_blip):
    once = an.censor_blips(s, max_blip)
    np.testing.assert_array_equal(an.censor_blips(once, max_blip), once)
    assert once.shape == s.shape
    if s.size:
        assert once[0] == s[0]
        starts = np.concatenate([[0], np.flatnonzero(once[1:] != once[:-1]) + 1, [s.size]])
        assert (np.diff(starts)[1:] > max_blip).all()  # every run after the first is long
        assert set(once.tolist()) <= set(s.tolist())


@settings(max_examples=200, deadline=None)
@given(sequences, st.sets(st.integers(0, 3), max_size=3), st.integers(0, 3))
def test_converged_stays_optimal(s, opt, max_blip):
    p = an.convergence_period(s, opt, max_blip)
    censored = an.censor_blips(s, max_blip)
    if p >= 0:
        assert np.isin(censored[p:], list(opt)).all()
        assert p == 0 or censored[p - 1] not in opt
        assert s[p] in opt  # the entry is a real entry, not a censored one
    else:
        assert s.size == 0 or censored[-1] not in opt


# -- the landscape against the trials: held velocities ---------------------------------------------


def test_executed_codes_from_actions_of_active_modules():
    # (trials 1, periods 2, modules 4); module 1 is passive and must not enter the code
    action = np.array([[[2, 1, 1, 0], [0, 2, 2, 1]]])
    np.testing.assert_array_equal(an.executed_codes(action, [0, 2, 3]), [[2 * 9 + 1 * 3 + 0, 7]])
    np.testing.assert_array_equal(
        an.executed_codes(action, [0, 2, 3]),
        an.controller_codes(np.eye(3)[action], [0, 2, 3]),  # one-hot Q prefers the action taken
    )
    with pytest.raises(ValueError):
        an.executed_codes(np.zeros(3))


def test_run_position_counts_within_runs():
    np.testing.assert_array_equal(an.run_position(seq("AABAAAC")), [1, 2, 1, 1, 2, 3, 1])
    np.testing.assert_array_equal(
        an.run_position(np.stack([seq("AB"), seq("BB")])), [[1, 1], [1, 2]]
    )


def test_held_velocity_known_answer():
    # trial 0: A A A B B A (rewards 1..6); trial 1: B B B B C C (rewards 10..60); period 2 s
    codes = np.stack([seq("AAABBA"), seq("BBBBCC")])
    reward = np.array([[1, 2, 3, 4, 5, 6], [10, 20, 30, 40, 50, 60]], float)
    h = an.held_velocity(codes, reward, 2.0, min_held=2)
    np.testing.assert_array_equal(h["code"], [A, B, C])
    np.testing.assert_array_equal(h["n_periods"], [2, 4, 1])  # A: p1,p2; B: t0 p4, t1 p1-3
    np.testing.assert_array_equal(h["n_trials"], [1, 2, 1])
    np.testing.assert_allclose(h["mean_velocity"], [2.5 / 2, (5 + 20 + 30 + 40) / 4 / 2, 30.0])
    np.testing.assert_allclose(h["std_velocity"][0], 0.25)
    h3 = an.held_velocity(codes, reward, 2.0, min_held=3)
    np.testing.assert_array_equal(h3["code"], [A, B])
    np.testing.assert_allclose(h3["mean_velocity"], [1.5, 17.5])
    one = an.held_velocity(seq("AAABBA"), reward[0], 1.0, min_held=1)  # one trial, 1-D
    np.testing.assert_allclose(one["mean_velocity"], [(1 + 2 + 3 + 6) / 4, 4.5])
    with pytest.raises(ValueError):
        an.held_velocity(codes, reward[:, :3], 1.0, 2)
    with pytest.raises(ValueError):
        an.held_velocity(codes, reward, 1.0, 0)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.lists(st.integers(0, 3), min_size=5, max_size=5), min_size=1, max_size=4),
    st.integers(1, 4),
)
def test_held_velocity_against_a_loop(rows, min_held):
    codes = np.array(rows)
    reward = np.arange(codes.size, dtype=float).reshape(codes.shape) ** 1.5
    h = an.held_velocity(codes, reward, 7.0, min_held)
    want: dict = {}
    for i, row in enumerate(codes):
        k = 0
        for p, c in enumerate(row):
            k = k + 1 if p and c == row[p - 1] else 1
            if k >= min_held:
                want.setdefault(int(c), []).append((i, reward[i, p] / 7.0))
    assert h["code"].tolist() == sorted(want)
    for j, c in enumerate(h["code"]):
        vals = [v for _, v in want[int(c)]]
        assert h["n_periods"][j] == len(vals)
        assert h["n_trials"][j] == len({i for i, _ in want[int(c)]})
        np.testing.assert_allclose(h["mean_velocity"][j], np.mean(vals))
        np.testing.assert_allclose(h["std_velocity"][j], np.std(vals), atol=1e-12)


def test_held_profile_by_position_in_the_run():
    codes = np.stack([seq("AAABBA"), seq("BBBBCC")])
    reward = np.array([[1, 2, 3, 4, 5, 6], [10, 20, 30, 40, 50, 60]], float)
    p = an.held_profile(codes, reward, 1.0, max_position=3)
    np.testing.assert_array_equal(p["code"], [A, B, C])
    np.testing.assert_array_equal(p["position"], [1, 2, 3])
    np.testing.assert_array_equal(p["n_periods"], [[2, 1, 1], [2, 2, 2], [1, 1, 0]])
    np.testing.assert_allclose(p["mean_velocity"][0], [3.5, 2, 3])  # A: p1 {1, 6}, p2 {2}, p3 {3}
    np.testing.assert_allclose(p["mean_velocity"][1], [7, 12.5, 35])  # B: {4,10} {5,20} {30,40}
    assert np.isnan(p["mean_velocity"][2, 2])
    # pooled positions agree with held_velocity from the last one on
    h = an.held_velocity(codes, reward, 1.0, 3)
    np.testing.assert_allclose(h["mean_velocity"], p["mean_velocity"][:2, 2])


def test_first_entry_convergence_as_the_paper_measured_it():
    """The first entry into the set that is then held 10 periods; fallbacks allowed, counted."""
    opt = [7, 8]

    def conv(seq, hold=10):
        return an.first_entry_convergence(np.asarray(seq), opt, hold=hold)

    # enters at 5 and stays: period 5, no fallbacks
    assert conv([1] * 5 + [7] * 20) == (5, 0)
    # a 2-period blip into the set before is censored away, a held entry at 12 counts
    assert conv([1] * 10 + [7, 7] + [1] + [8] * 15) == (13, 0)
    # enters at 3, held 10, then falls back twice (the last-period stricter rule says "not
    # converged at the end"; this one says converged at 3 with 2 fallbacks)
    seq = [1] * 3 + [7] * 10 + [1] * 4 + [8] * 5 + [1] * 3
    assert conv(seq) == (3, 2)
    assert an.convergence_period(seq, opt) == -1
    # never inside: not converged
    assert conv([1] * 30) == (-1, 0)
    # entering in the last periods, too late to be held 10: not converged
    assert conv([1] * 25 + [7] * 5) == (-1, 0)
    assert conv([1] * 25 + [7] * 5, hold=5) == (25, 0)
    # an entry held fewer than `hold` periods, then a later held one: the later one
    assert conv([1] * 2 + [7] * 4 + [1] * 4 + [8] * 12) == (10, 0)
    # batched over trials
    periods, falls = an.first_entry_convergence(np.array([[1] * 5 + [7] * 20, [1] * 25]), opt)
    np.testing.assert_array_equal(periods, [5, -1])
    np.testing.assert_array_equal(falls, [0, 0])
    with pytest.raises(ValueError, match="hold must be >= 1"):
        conv([7] * 3, hold=0)


def test_first_entry_edges_blips_after_the_entry_and_moves_within_the_set():
    """The edges of the paper's rule: an entry exactly `hold` periods before the end counts, one
    period later does not; a blip out of the set after the entry is neither a fallback nor a
    break in the hold; moves within the set hold it; each real fallback counts once.
    """
    opt = [B, C]

    def conv(text, hold=10):
        return an.first_entry_convergence(seq(text), opt, hold=hold)

    assert conv("A" * 20 + "B" * 10) == (20, 0)  # held exactly 10 periods, to the end
    assert conv("A" * 21 + "B" * 9) == (-1, 0)  # 9 left: too late, though in the set at the end
    assert an.convergence_period(seq("A" * 21 + "B" * 9), opt) == 21  # the stricter rule has it
    # a 2-period blip out of the set after 6 periods in it: censored, so held 14 from period 3
    assert conv("AAA" + "B" * 6 + "AA" + "B" * 6 + "A" * 5) == (3, 1)  # (the last 5: a fallback)
    # moving B -> C -> B inside the set holds it
    assert conv("AA" + "BBBB" + "CCCC" + "BBBB") == (2, 0)
    # three fallbacks of 3 periods each, the last one at the end
    assert conv("A" + "B" * 10 + ("AAA" + "C" * 4) * 2 + "AAA") == (1, 3)
    # blips into the set and out of it never add up to an entry
    assert conv(("AAA" + "BB") * 10) == (-1, 0)
    # max_blip 0 censors nothing: a 1-period fallback counts
    assert an.first_entry_convergence(seq("A" + "B" * 10 + "A" + "B" * 3), opt, 10, 0) == (1, 1)


def test_transitions_before_convergence_by_either_rule():
    """Table 1 counts up to the first held entry by the paper's rule, and up to the return after
    the last fallback by the stricter one.
    """
    s = an.letters_to_code
    opt = {"LL"}
    fallback = [s("SS")] * 3 + [s("RS")] * 3 + [s("LL")] * 12 + [s("LS")] * 4 + [s("LL")] * 10
    late = [s("SS")] * 20 + [s("LL")] * 5  # in the set only for its last 5 periods
    codes = np.array([fallback, late + [s("LL")] * 7])
    first = an.transitions_before_convergence(codes, 2, opt, rule=an.FIRST_ENTRY)
    np.testing.assert_array_equal(first["per_trial"], [2, 1])
    assert first["size_counts"] == {1: 1, 2: 2}
    end = an.transitions_before_convergence(codes, 2, opt, rule=an.AT_END)
    np.testing.assert_array_equal(end["per_trial"], [4, 1])
    short = an.transitions_before_convergence(np.array([late]), 2, opt, rule=an.FIRST_ENTRY)
    assert short["n_converged"] == 0 and short["n_counted"] == 0
    assert an.transitions_before_convergence(np.array([late]), 2, opt, rule=an.AT_END)[
        "n_converged"] == 1  # fmt: skip
    with pytest.raises(ValueError, match="rule must be one of"):
        an.transitions_before_convergence(codes, 2, opt, rule="last")


def test_label_permutation_p_tells_apart_two_strategies_final_controllers():
    same = ["LRLR", "RLRL"] * 5
    assert an.label_permutation_p(same, list(reversed(same))) == 1.0  # identical frequencies
    # a shuffle as far apart as 15 LRLR against 15 RRLL has chance 2 / C(30, 15) ~ 1e-8
    apart = an.label_permutation_p(["LRLR"] * 15, ["RRLL"] * 15, n=500)
    assert apart == pytest.approx(1 / 501)  # the smallest P 500 shuffles can give
    mixed = an.label_permutation_p(["A"] * 6 + ["B"] * 4, ["A"] * 4 + ["B"] * 6, n=500)
    assert 0.2 < mixed < 1.0  # 10 trials each cannot tell 60/40 from 40/60
    assert mixed == an.label_permutation_p(["A"] * 6 + ["B"] * 4, ["A"] * 4 + ["B"] * 6, n=500)
    assert np.isnan(an.label_permutation_p([], ["A"]))
