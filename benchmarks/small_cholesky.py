"""Cholesky factor and solve of one small SPD matrix as one Pallas kernel each (experimental).

On a GPU MJX factors and solves its nv x nv matrices with cuSOLVER potrf and two cuBLAS
triangular solves, about 70 us of fixed cost per factor-and-solve whatever the size
(benchmarks/cholesky.py): some 0.5 ms of a lone robot's 1.3 ms step. Here each is one kernel
that keeps the (padded) matrix in registers: unrolled right-looking Cholesky, forward and back
substitution. `factor` returns the lower factor L (A = L L^T) padded to N x N; `solve` takes it.
Under `vmap` (a batch of trials) Pallas adds a grid axis: one program per matrix.

Also `block_diagonal`: inside it an nv x nv matrix is factored and solved as its diagonal
blocks (a packed world's robots, packed.py), a batch of small factorizations instead of one
large one (H100: 81 against 231 us for the eight paper robots at 40 trials, NOTES).

Neither is used unless switched on (MJX_ATRON_SMALL_CHOLESKY=1 in mjx_import.py;
MJX_ATRON_BLOCK_SOLVE=1 in packed.py): their effect on a step's speed is unmeasured so far, and
they change float rounding against the library's dense factorization.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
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


SMALL = False  # route n <= MAX_N through the kernels above (MJX_ATRON_SMALL_CHOLESKY=1)
_LAYOUT: contextvars.ContextVar = contextvars.ContextVar("block_layout", default=None)


@dataclasses.dataclass(frozen=True)
class BlockLayout:
    """The diagonal blocks of an nv x nv matrix: idx (R, nb) dof indices, nv where padded."""

    nv: int
    idx: np.ndarray

    @classmethod
    def of(cls, nv: int, blocks: list[np.ndarray]) -> BlockLayout:
        nb = max(len(b) for b in blocks)
        idx = np.full((len(blocks), nb), nv, np.int32)
        for r, b in enumerate(blocks):
            idx[r, : len(b)] = b
        return cls(nv, idx)

    @property
    def padded(self) -> np.ndarray:
        """(R, nb, nb) True where a block's row or column is padding."""
        pad = self.idx == self.nv
        return pad[:, :, None] | pad[:, None, :]


@contextlib.contextmanager
def block_diagonal(layout: BlockLayout):
    """While tracing inside, factor and solve matrices of layout.nv block by block. Only for
    matrices that are block diagonal so (a packed world's mass matrix, Newton Hessian and
    implicit-integrator matrix: no dof of one robot couples to another's).
    """
    token = _LAYOUT.set(layout)
    try:
        yield
    finally:
        _LAYOUT.reset(token)


def _blocks(a, layout: BlockLayout):
    i, j = layout.idx[:, :, None], layout.idx[:, None, :]
    blocks = a.at[i, j].get(mode="fill", fill_value=0.0)
    eye = jnp.eye(layout.idx.shape[1], dtype=a.dtype)
    return jnp.where(layout.padded, eye, blocks)


def _block_factor(a, layout: BlockLayout):
    blocks = _blocks(a, layout)
    low = jax.vmap(factor)(blocks) if SMALL else jax.lax.linalg.cholesky(blocks)
    low = jnp.where(layout.padded, 0.0, low)
    i, j = layout.idx[:, :, None], layout.idx[:, None, :]
    return jnp.zeros_like(a).at[i, j].set(low, mode="drop")


def _block_solve(low, b, layout: BlockLayout):
    lb = _blocks(low, layout)
    bb = b.at[layout.idx].get(mode="fill", fill_value=0.0)
    if SMALL:
        xb = jax.vmap(solve)(lb, bb)
    else:
        y = jax.lax.linalg.triangular_solve(lb, bb[..., None], left_side=True, lower=True)
        xb = jax.lax.linalg.triangular_solve(lb, y, left_side=True, lower=True, transpose_a=True)[
            ..., 0
        ]
    return jnp.zeros_like(b).at[layout.idx].set(xb, mode="drop")


def cho_factor(a, lower: bool = False, **kwargs):
    """jax.scipy.linalg.cho_factor as MJX calls it: block by block inside `block_diagonal`,
    small matrices by this module's kernel when SMALL, else the library. Its factor is for
    `cho_solve` below alone (`install` puts both in place).
    """
    layout = _LAYOUT.get()
    if layout is not None and a.shape[-1] == layout.nv:
        return _block_factor(a, layout), lower
    if SMALL and a.shape[-1] <= MAX_N:
        return factor(a), lower
    return STOCK_CHO_FACTOR(a, lower=lower, **kwargs)


def cho_solve(c_and_lower, b, **kwargs):
    """jax.scipy.linalg.cho_solve for a factor from `cho_factor` above."""
    c, _ = c_and_lower
    layout = _LAYOUT.get()
    ours = (layout is not None and c.shape[-1] == layout.nv) or (SMALL and c.shape[-1] <= MAX_N)
    if not ours:
        return STOCK_CHO_SOLVE(c_and_lower, b, **kwargs)
    if b.ndim == 2:  # several right-hand sides: one at a time
        return jax.vmap(lambda col: cho_solve(c_and_lower, col), in_axes=1, out_axes=1)(b)
    if layout is not None and c.shape[-1] == layout.nv:
        return _block_solve(c, b, layout)
    return solve(c, b)


def kernels() -> str:
    """What factors a lone robot's small matrices now: "small-kernels" (SMALL) or "library"."""
    on = jax.scipy.linalg.cho_factor is cho_factor
    return "small-kernels" if on and SMALL else "library"


STOCK_CHO_FACTOR = jax.scipy.linalg.cho_factor
STOCK_CHO_SOLVE = jax.scipy.linalg.cho_solve


def install(on: bool = True, small: bool | None = None) -> None:
    """Route jax.scipy.linalg.cho_factor / cho_solve (MJX's mass-matrix factor, Newton step
    and implicit integrator) through this module (on=False: the library path again), with
    the small-matrix kernels if `small`. Process wide: jax.scipy.linalg is one module; nothing
    else in this package calls these, and outside `block_diagonal` with small off the routing
    passes straight to the library.
    """
    global SMALL
    if small is not None:
        SMALL = small
    jax.scipy.linalg.cho_factor = cho_factor if on else STOCK_CHO_FACTOR
    jax.scipy.linalg.cho_solve = cho_solve if on else STOCK_CHO_SOLVE
