"""Cholesky factor and solve of one small SPD matrix as one Pallas kernel each (experimental).

On a GPU MJX factors and solves its nv x nv matrices with cuSOLVER potrf and two cuBLAS
triangular solves, about 70 us of fixed cost per factor-and-solve whatever the size
(benchmarks/cholesky.py): some 0.5 ms of a lone robot's 1.3 ms step. Here each is one kernel
that keeps the (padded) matrix in registers: unrolled right-looking Cholesky, forward and back
substitution. `factor` returns the lower factor L (A = L L^T) padded to N x N; `solve` takes it.
Under `vmap` (a batch of trials) Pallas adds a grid axis: one program per matrix.

Not used unless `install()` is called (opt-in: MJX_ATRON_SMALL_CHOLESKY=1, see mjx_import.py):
its speed is unmeasured so far, and it changes float rounding against cuSOLVER.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
from jax.experimental import pallas as pl

MAX_N = 64  # larger matrices keep the library path (registers would spill)


def _padded(n: int) -> int:
    return max(16, 1 << (n - 1).bit_length())


def _factor_kernel(n: int, a_ref, l_ref):
    a = a_ref[...]
    size = a.shape[0]
    rows = jax.lax.broadcasted_iota(jnp.int32, (size, size), 0)
    cols = jax.lax.broadcasted_iota(jnp.int32, (size, size), 1)
    idx = jax.lax.broadcasted_iota(jnp.int32, (size,), 0)  # (no slicing: Triton has none)
    low = jnp.zeros_like(a)
    for j in range(n):
        col = jnp.sum(jnp.where(cols == j, a, 0.0), axis=1)  # (N,) column j of what is left
        pivot = jnp.sqrt(jnp.sum(jnp.where(idx == j, col, 0.0)))
        lcol = jnp.where(idx >= j, col / pivot, 0.0)  # L[:, j], L[j, j] = pivot
        low = jnp.where(cols == j, lcol[:, None], low)
        a = a - lcol[:, None] * lcol[None, :]
    eye = jnp.where(rows == cols, 1.0, 0.0)
    l_ref[...] = jnp.where((rows >= n) | (cols >= n), eye, low).astype(l_ref.dtype)


def _solve_kernel(n: int, l_ref, b_ref, x_ref):
    low = l_ref[...]
    b = b_ref[...]
    size = low.shape[0]
    rows = jax.lax.broadcasted_iota(jnp.int32, (size, size), 0)
    cols = jax.lax.broadcasted_iota(jnp.int32, (size, size), 1)
    idx = jax.lax.broadcasted_iota(jnp.int32, (size,), 0)
    y = jnp.zeros_like(b)
    for i in range(n):  # L y = b
        row = jnp.sum(jnp.where(rows == i, low, 0.0), axis=0)
        diag = jnp.sum(jnp.where(idx == i, row, 0.0))
        bi = jnp.sum(jnp.where(idx == i, b, 0.0))
        y = jnp.where(idx == i, (bi - jnp.sum(row * y)) / diag, y)
    x = jnp.zeros_like(b)
    for i in reversed(range(n)):  # L^T x = y
        col = jnp.sum(jnp.where(cols == i, low, 0.0), axis=1)  # L[:, i] = row i of L^T
        diag = jnp.sum(jnp.where(idx == i, col, 0.0))
        yi = jnp.sum(jnp.where(idx == i, y, 0.0))
        x = jnp.where(idx == i, (yi - jnp.sum(col * x)) / diag, x)
    x_ref[...] = x.astype(x_ref.dtype)


def _interpret() -> bool:
    return jax.default_backend() == "cpu"


def factor(a: jax.Array) -> jax.Array:
    """The lower factor L (n x n) with a = L L^T, for one SPD n x n matrix."""
    n = a.shape[-1]
    size = _padded(n)
    padded = jnp.eye(size, dtype=a.dtype).at[:n, :n].set(a)
    low = pl.pallas_call(
        functools.partial(_factor_kernel, n),
        out_shape=jax.ShapeDtypeStruct((size, size), a.dtype),
        interpret=_interpret(),
    )(padded)
    return low[:n, :n]


def solve(low: jax.Array, b: jax.Array) -> jax.Array:
    """The x with (L L^T) x = b, for L from `factor` and a vector b."""
    n = b.shape[-1]
    size = _padded(n)
    padded_low = jnp.eye(size, dtype=low.dtype).at[:n, :n].set(low)
    padded_b = jnp.zeros(size, b.dtype).at[:n].set(b)
    x = pl.pallas_call(
        functools.partial(_solve_kernel, n),
        out_shape=jax.ShapeDtypeStruct((size,), b.dtype),
        interpret=_interpret(),
    )(padded_low, padded_b)
    return x[:n]


def cho_factor(a, lower: bool = False, **kwargs):
    """jax.scipy.linalg.cho_factor as MJX calls it; small matrices: this module's factor (then
    only `cho_solve` below can use it, which `install` puts in place together).
    """
    if a.shape[-1] > MAX_N:
        return STOCK_CHO_FACTOR(a, lower=lower, **kwargs)
    return factor(a), lower


def cho_solve(c_and_lower, b, **kwargs):
    """jax.scipy.linalg.cho_solve for a factor from `cho_factor` above."""
    c, _ = c_and_lower
    if c.shape[-1] > MAX_N:
        return STOCK_CHO_SOLVE(c_and_lower, b, **kwargs)
    if b.ndim != 1:
        raise ValueError("small_cholesky.cho_solve solves for one vector")
    return solve(c, b)


STOCK_CHO_FACTOR = jax.scipy.linalg.cho_factor
STOCK_CHO_SOLVE = jax.scipy.linalg.cho_solve


def install(on: bool = True) -> None:
    """Route jax.scipy.linalg.cho_factor / cho_solve (MJX's mass-matrix factor, Newton step
    and implicit integrator) through this module (on=False: the library path again). Process
    wide: jax.scipy.linalg is one module; nothing else in this package calls these.
    """
    jax.scipy.linalg.cho_factor = cho_factor if on else STOCK_CHO_FACTOR
    jax.scipy.linalg.cho_solve = cho_solve if on else STOCK_CHO_SOLVE
