"""A landscape's second stage on synthetic landscapes: a planted best is found, near-ties tie."""

import numpy as np
import pytest

from mjx_atron.study.refine import read_csv, refine, summary, top_codes, write_csv


def synthetic(true: np.ndarray, noise: float, seed: int):
    """evaluate(codes, repeats) of a landscape whose controller c runs at true[c] + noise."""
    rng = np.random.default_rng(seed)

    def evaluate(codes, repeats):
        return true[codes][:, None] + noise * rng.standard_normal((len(codes), repeats))

    return evaluate


def test_a_planted_best_is_found_though_the_screen_ranks_a_lucky_one_first():
    rng = np.random.default_rng(0)
    true = rng.uniform(0.010, 0.030, 729)
    true[417] = 0.040  # the planted best
    evaluate = synthetic(true, noise=0.008, seed=1)
    screen = evaluate(np.arange(729), 2).mean(axis=1)  # a cheap, noisy screen
    assert screen.argmax() != 417  # the screen's maximum is a lucky draw, not the best
    r = refine(evaluate, np.arange(729), screen, top_k=32, repeats=40)
    assert r.best == 417
    assert r.tied.sum() == 1  # clearly ahead of every other
    assert abs(r.mean[0] - 0.040) < 3 * r.se[0]
    lucky = int(screen.argmax())  # its screened velocity was biased up: refined, it falls back
    assert r.mean[r.codes == lucky][0] < screen.max() - 3 * r.se[r.codes == lucky][0]


def test_a_noisy_near_tie_is_reported_as_a_tie():
    true = np.full(81, 0.010)
    true[[5, 60]] = [0.0300, 0.0301]  # two gaits 0.3% apart, noise 20x that
    evaluate = synthetic(true, noise=0.002, seed=2)
    r = refine(evaluate, np.arange(81), true + 0.0, top_k=8, repeats=10)
    assert set(r.codes[r.tied].tolist()) == {5, 60}
    assert set(r.codes[r.optimal].tolist()) == {5, 60}


def test_controllers_the_trials_ended_on_are_always_refined():
    codes, mean = np.arange(10), np.arange(10.0)
    np.testing.assert_array_equal(top_codes(codes, mean, 3, include=[0, 9]), [9, 8, 7, 0])
    evaluate = synthetic(np.arange(10) / 100.0, noise=1e-4, seed=3)
    r = refine(evaluate, codes, mean, top_k=3, repeats=5, include=[0])
    assert set(r.codes.tolist()) == {9, 8, 7, 0} and r.best == 9
    with pytest.raises(ValueError, match="repeats >= 2"):
        refine(evaluate, codes, mean, repeats=1)


def test_a_refinement_is_completed_by_running_only_what_it_lacks():
    """known=: the controllers it holds are kept, only the others run, and the result is the
    refinement of them all at once (each controller's runs depend on its code alone here too).
    """
    true = np.linspace(0.01, 0.03, 27)

    def evaluate(codes, repeats):  # deterministic per code, as the landscape's headings are
        ran.extend(codes.tolist())
        return np.stack([true[c] + 1e-3 * np.random.default_rng(int(c)).standard_normal(repeats)
                         for c in codes])  # fmt: skip

    codes, screen = np.arange(27), true.copy()
    ran = []
    first = refine(evaluate, codes, screen, top_k=3, repeats=6)
    assert sorted(ran) == [24, 25, 26]
    ran = []
    more = refine(evaluate, codes, screen, top_k=3, repeats=6, include=[0, 25], known=first)
    assert ran == [0]  # only the final controller it lacked
    ran = []
    whole = refine(evaluate, codes, screen, top_k=3, repeats=6, include=[0, 25])
    np.testing.assert_array_equal(more.codes, whole.codes)
    np.testing.assert_allclose(more.mean, whole.mean)
    assert more.top_k == 3 and not more.lacks(codes, screen, 3, [0])
    assert first.lacks(codes, screen, 3, [0, 25]) == [0]
    ran = []
    refine(evaluate, codes, screen, top_k=3, repeats=8, include=[0], known=first)
    assert sorted(ran) == [0, 24, 25, 26]  # other runs per controller: all of them anew


def test_a_refinement_round_trips_through_its_csv(tmp_path):
    r = refine(synthetic(np.linspace(0.01, 0.03, 9), 1e-3, 4), np.arange(9),
               np.linspace(0.01, 0.03, 9), top_k=4, repeats=5)  # fmt: skip
    write_csv(r, 2, tmp_path / "r.csv")
    back = read_csv(tmp_path / "r.csv", r.runs, r.tolerance, r.top_k)
    np.testing.assert_array_equal(back.codes, r.codes)
    np.testing.assert_allclose(back.mean, r.mean, rtol=1e-5)
    np.testing.assert_allclose(back.se, r.se, rtol=1e-5)
    s = summary(back, 2)
    assert s["best"] == "LL" and s["controllers"] == 4 and s["runs_each"] == 5  # code 8: "LL"
    assert s["edge_outside_noise"] == (s["edge_z"] >= 2.0)
    (tmp_path / "bad.csv").write_text("controller,velocity\nSS,0.1\n")
    with pytest.raises(ValueError, match="not a refinement"):
        read_csv(tmp_path / "bad.csv", 5, 0.1)
