"""The experimental one-kernel Cholesky (Pallas, interpreted on a CPU) against NumPy."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_atron.batch import small_cholesky


@pytest.mark.parametrize("n", [3, 18, 33])
def test_factor_and_solve_match_numpy(n):
    rng = np.random.default_rng(n)
    a = rng.normal(size=(4, n, n))
    a = (a @ a.transpose(0, 2, 1) + n * np.eye(n)).astype(np.float32)
    b = rng.normal(size=(4, n)).astype(np.float32)
    low = jax.vmap(small_cholesky.factor)(jnp.asarray(a))
    x = jax.vmap(small_cholesky.solve)(low, jnp.asarray(b))
    np.testing.assert_allclose(low, np.linalg.cholesky(a.astype(np.float64)), atol=1e-5)
    want = np.linalg.solve(a.astype(np.float64), b[..., None].astype(np.float64))[..., 0]
    np.testing.assert_allclose(x, want, rtol=1e-4, atol=1e-6)


def test_install_routes_small_matrices_and_leaves_large_ones_to_the_library():
    n_big = small_cholesky.MAX_N + 1
    big = jnp.eye(n_big) * 4.0
    small_cholesky.install(small=True)
    try:
        c_small = jax.scipy.linalg.cho_factor(jnp.eye(5) * 4.0)
        c_big = jax.scipy.linalg.cho_factor(big)
        x_small = jax.scipy.linalg.cho_solve(c_small, jnp.ones(5))
        x_big = jax.scipy.linalg.cho_solve(c_big, jnp.ones(n_big))
    finally:
        small_cholesky.install(False, small=False)
    assert jax.scipy.linalg.cho_factor is small_cholesky.STOCK_CHO_FACTOR
    np.testing.assert_allclose(c_small[0], 2.0 * np.eye(5), atol=1e-6)  # the lower factor
    np.testing.assert_allclose(x_small, np.full(5, 0.25), rtol=1e-6)
    np.testing.assert_allclose(x_big, np.full(n_big, 0.25), rtol=1e-6)


@pytest.mark.parametrize("small", [False, True])
def test_block_diagonal_factor_and_solve_match_the_dense_ones(small):
    """A packed world's matrices are block diagonal (one block per robot, blocks of any size,
    dofs in any order): block by block gives the dense answer.
    """
    rng = np.random.default_rng(2)
    nv, blocks = 12, [np.array([0, 1, 2, 7]), np.array([3, 4]), np.array([5, 6, 8, 9, 10, 11])]
    a = np.zeros((nv, nv))
    for b in blocks:
        m = rng.normal(size=(len(b), len(b)))
        a[np.ix_(b, b)] = m @ m.T + len(b) * np.eye(len(b))
    a = a.astype(np.float32)
    g = rng.normal(size=nv).astype(np.float32)
    layout = small_cholesky.BlockLayout.of(nv, blocks)
    small_cholesky.install(small=small)
    try:
        with small_cholesky.block_diagonal(layout):
            x = jax.jit(lambda a, g: jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(a), g))(
                a, g
            )
    finally:
        small_cholesky.install(False, small=False)
    np.testing.assert_allclose(x, np.linalg.solve(a.astype(np.float64), g), rtol=1e-4, atol=1e-6)


def test_a_run_records_which_kernels_factor_its_matrices():
    """config.factorization in run.json, so a resume with the other kernels is refused."""
    from mjx_atron.core.trial import TrialConfig
    from mjx_atron.sim.model import build_robot
    from mjx_atron.sim.morphology import get_robot
    from mjx_atron.study.run import group_meta

    morph = get_robot("two-wheeler")
    robot = build_robot(morph, "realistic")

    def recorded():
        return group_meta({}, morph, robot, TrialConfig(), 4, 2, 1)["config"]["factorization"]

    was, on = small_cholesky.SMALL, jax.scipy.linalg.cho_factor is small_cholesky.cho_factor
    try:
        small_cholesky.install(False, small=False)
        assert recorded() == "library"
        small_cholesky.install(True, small=True)
        assert recorded() == "small-kernels"
        small_cholesky.install(True, small=False)  # routed, but to the library
        assert recorded() == "library"
    finally:
        small_cholesky.install(on, small=was)
