"""A landscape's second stage on synthetic landscapes: a planted best is found, near-ties tie."""

import numpy as np
import pytest

from mjx_atron.study.refine import refine, top_codes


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
