"""MJX's constraint solver with fixed-trip-count loops: no device-to-host sync inside a step.

MJX 3.17 runs the Newton iterations in a `lax.while_loop`. Under `vmap` a batched while loop
evaluates "is any trial still iterating" on the device and copies that flag to the host every
iteration, so on a GPU each physics step waits for the host several times. Here the same loop is
a `lax.scan` of exactly `opt.iterations` trips that stops changing a trial once it has converged
(a select, as the batched while loop does), so a chunk of physics runs without the host. The
iterations and the tolerance test are MuJoCo's; `tests/sim/test_physics.py` checks the result
against MJX's own loop.

On a CPU there is no host round trip to save, and MJX's early exit (all trials of a batch
converged) makes its own loop faster with bit-identical results, so `solve` keeps MJX's loop
when tracing for the CPU.

`install()` swaps it into MJX (`mujoco.mjx._src.solver.solve`, looked up at each call by
`forward.py`); `batch.configure.configure()` calls it for the pinned MJX version only. The body
of `solve` follows MJX's (Apache-2.0, mujoco/mjx/_src/solver.py).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco

from mjx_atron.sim.mjx import mjx  # noqa: F401  (first: MJX's import, without its stdout chatter)

# isort: split
from mujoco.mjx._src import math as mjx_math
from mujoco.mjx._src import solver as mjx_solver
from mujoco.mjx._src.types import DisableBit, OptionJAX, SolverType

STOCK_SOLVE = mjx_solver.solve
STOCK_WHILE_LOOP_SCAN = mjx_solver._while_loop_scan


def bounded_while(cond_fun, body_fun, init_val, max_iter: int):
    """`while cond(v): v = body(v)`, at most max_iter times, as a scan with selects."""

    def trip(carry, _):
        val, going = carry
        new = body_fun(val)
        val = jax.tree.map(lambda a, b: jnp.where(going, a, b), new, val)
        return (val, going & cond_fun(val)), None

    (val, _), _ = jax.lax.scan(trip, (init_val, cond_fun(init_val)), None, length=max_iter)
    return val


def solve(m, d):
    """Finds forces that satisfy constraints (MJX's `solver.solve`, fixed-trip loop off CPU)."""
    if jax.default_backend() == "cpu" and not FORCE_FIXED:
        return STOCK_SOLVE(m, d)
    return fixed_trip_solve(m, d)


FORCE_FIXED = False  # tests set it to check the fixed loop on a CPU


def fixed_trip_solve(m, d):
    """MJX's `solver.solve` with the Newton loop as a scan of opt.iterations trips."""
    if not isinstance(m.opt._impl, OptionJAX):
        raise ValueError("solve requires JAX backend implementation.")

    def cond(ctx):
        improvement = mjx_solver._rescale(m, d, ctx.prev_cost - ctx.cost)
        gradient = mjx_solver._rescale(m, d, mjx_math.norm(ctx.grad))
        done = ctx.solver_niter >= m.opt.iterations
        done |= improvement < m.opt.tolerance
        done |= gradient < m.opt.tolerance
        return ~done

    def body(ctx):
        ctx = mjx_solver._linesearch(m, d, ctx)
        prev_grad, prev_mgrad = ctx.grad, ctx.Mgrad
        ctx = mjx_solver._update_constraint(m, d, ctx)
        ctx = mjx_solver._update_gradient(m, d, ctx)
        if m.opt.solver == SolverType.NEWTON:
            search = -ctx.Mgrad
        else:  # Polak-Ribiere conjugate gradient
            beta = jnp.dot(ctx.grad, ctx.Mgrad - prev_mgrad)
            beta = beta / jnp.maximum(mujoco.mjMINVAL, jnp.dot(prev_grad, prev_mgrad))
            search = -ctx.Mgrad + jnp.maximum(0, beta) * ctx.search
        return ctx.replace(search=search, solver_niter=ctx.solver_niter + 1)

    qacc = d.qacc_smooth
    if not m.opt.disableflags & DisableBit.WARMSTART:
        warm = mjx_solver.Context.create(m, d.replace(qacc=d.qacc_warmstart), grad=False)
        smooth = mjx_solver.Context.create(m, d.replace(qacc=d.qacc_smooth), grad=False)
        qacc = jnp.where(warm.cost < smooth.cost, d.qacc_warmstart, d.qacc_smooth)
    d = d.replace(qacc=qacc)

    ctx = mjx_solver.Context.create(m, d)
    if m.opt.iterations == 1:
        ctx = body(ctx)
    else:
        ctx = bounded_while(cond, body, ctx, m.opt.iterations)

    return d.tree_replace(
        {
            "qfrc_constraint": ctx.qfrc_constraint,
            "qacc": ctx.qacc,
            "_impl.efc_force": ctx.efc_force,
        }
    )


def install(fixed: bool = True) -> None:
    """Use the fixed-trip loops in MJX (or, with fixed=False, MJX's own loops again)."""
    mjx_solver.solve = solve if fixed else STOCK_SOLVE
    mjx_solver._while_loop_scan = bounded_while if fixed else STOCK_WHILE_LOOP_SCAN
