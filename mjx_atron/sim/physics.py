"""Physics engines: the MJX implementation a trial steps with (`jax` or `warp`), and its budgets.

Everything above the physics (actions, learner, reward, chunking, resume, divergence, the run
folder) is the same code for both; an engine only puts the model on the device, makes the
data of one trial, freezes a diverged trial and reports how much of its budgets a step used.

- `jax`: MJX's own implementation, XLA programs on any jax device (the CPU tests use it).
- `warp`: MJX's MuJoCo Warp implementation (warp-lang), called through XLA FFI with CUDA-graph
  capture: about 100 kernels a physics step where `jax` launches about 800. Its contacts live
  in one pool for the whole batch (`contacts` per world x worlds) and its constraint rows in
  fixed per-world arrays (`rows`); a step past either budget would drop contacts silently, so
  every step records the peak it used and the runner stops with a one-line `BudgetError`
  naming the flag that raises the budget.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
import os
import warnings
from functools import cache
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco

from mjx_atron.sim.engines import ENGINES
from mjx_atron.sim.mjx import mjx

# MuJoCo Warp writes at most this many contacts for one pair of geoms here: a hemisphere and the
# floor (its plane-mesh collider) or, with self-collision, two hemispheres (its convex collider's
# multi-contact, MJ_MAXCONPAIR capped at 4 by its witness arrays); a pyramidal friction cone of
# condim 3 takes 2 (3 - 1) constraint rows a contact. Every hemisphere may touch the floor (a
# robot can tip over) and every self-collision pair may touch at once, so these budgets cannot
# overflow.
CONTACTS_PER_PAIR = 4
ROWS_PER_CONTACT = 4
WARP_CACHE = Path.home() / ".cache" / "mjx-atron" / "warp"


class EngineError(ValueError):
    """An engine that was asked for but cannot run here, or a budget too small; one line."""


class BudgetError(EngineError):
    """A physics step needed more contacts or constraint rows than its budget; one line."""


@dataclasses.dataclass(frozen=True)
class Budget:
    """Per-world capacities of the warp engine: contacts and constraint rows."""

    contacts: int
    rows: int

    def as_dict(self) -> dict:
        return {"contacts_per_world": self.contacts, "rows_per_world": self.rows}


def collision_pairs(robot) -> int:
    """Geom pairs that can touch: every hemisphere with the floor, and the model's explicit
    pairs (the self-collisions of robots that have them, model.py; none otherwise).
    """
    return len(robot.hemisphere_geoms) + int(robot.mj_model.npair)


def budget_for(robot, contacts: int = 0, rows: int = 0) -> Budget:
    """The warp budgets of a robot (or packed world): from the model unless given (> 0)."""
    contacts = contacts or CONTACTS_PER_PAIR * collision_pairs(robot)
    return Budget(contacts, rows or ROWS_PER_CONTACT * contacts)


@cache
def warp_available() -> bool:
    """Whether MJX's warp implementation can be used: warp-lang imports and MJX found it."""
    with contextlib.redirect_stdout(io.StringIO()):
        from mujoco.mjx import warp as mjx_warp
    return bool(mjx_warp.WARP_INSTALLED)


def default_engine() -> str:
    """`warp` where a CUDA GPU and warp-lang are present, `jax` elsewhere."""
    return "warp" if jax.default_backend() == "gpu" and warp_available() else "jax"


def resolve(name: str | None) -> str:
    """The engine to use for a request (None: `default_engine()`); EngineError if unusable."""
    if name is None or name == "auto":
        return default_engine()
    if name not in ENGINES:
        raise EngineError(f"unknown engine {name!r}; choose from {', '.join(ENGINES)}")
    if name == "warp" and not warp_available():
        raise EngineError(
            "engine warp needs the warp-lang package (pip install 'mjx-atron[warp]', or "
            "bash setup.sh on a machine with an NVIDIA GPU); use --engine jax"
        )
    return name


class JaxPhysics:
    """MJX's jax implementation: programs exported on CPU, no budgets."""

    name = "jax"
    exportable = True  # jax.export can save its programs (programs.py)
    compiler_options: dict = {}

    def __init__(self, robot, config):
        self.budget = None

    def put_model(self, mj_model):
        return put_model(mj_model, impl="jax")

    def make_data(self, mj_model, mx, worlds: int):
        return mjx.make_data(mx)

    def keep(self, frozen, old, new):
        """`old` where `frozen`, else `new` (one trial, inside the batch's vmap)."""
        return jax.tree.map(lambda a, b: jnp.where(frozen, a, b), old, new)

    def usage(self, d) -> jax.Array:
        return jnp.zeros(2, jnp.int32)

    def check(self, usage, worlds: int) -> None:
        pass

    def describe(self, worlds: int) -> dict:
        return {"engine": self.name}


class WarpPhysics:
    """MJX's MuJoCo Warp implementation: contacts and rows within a Budget."""

    name = "warp"
    exportable = False  # its FFI targets are registered per process; always traced
    # XLA puts even short runs of kernels into CUDA graphs (as MJX's own warp benchmark does)
    compiler_options = {"xla_gpu_graph_min_graph_size": 1}

    def __init__(self, robot, config):
        configure_warp()
        self.budget = budget_for(robot, config.contacts, config.rows)

    def put_model(self, mj_model):
        mx = put_model(warp_model(mj_model), impl="warp")
        # Overflows are detected from the step's counts (usage/check) and reported once as an
        # error; MuJoCo Warp's own warnings would print from every world of every step.
        opt = mx.opt.replace(_impl=mx.opt._impl.replace(warn_overflow=0))
        return mx.replace(opt=opt)

    def make_data(self, mj_model, mx, worlds: int):
        return mjx.make_data(warp_model(mj_model), impl="warp",
                             naconmax=self.budget.contacts * worlds, njmax=self.budget.rows)

    def keep(self, frozen, old, new):
        """`old` where `frozen`, else `new`, for the trial's own fields: the state MuJoCo steps
        from (and what it derived from it). The contact pool of the batch is shared by every
        world and rebuilt by each step, so it is left as the step wrote it.
        """
        where = lambda a, b: jnp.where(frozen, a, b)  # noqa: E731
        names = [f.name for f in dataclasses.fields(new) if f.name != "_impl"]
        return new.replace(**{n: where(getattr(old, n), getattr(new, n)) for n in names})

    def usage(self, d) -> jax.Array:
        """(contacts of the whole batch, constraint rows of this world) after a step."""
        impl = d._impl
        return jnp.stack([impl.nacon.reshape(()), impl.nefc.reshape(())]).astype(jnp.int32)

    def check(self, usage, worlds: int) -> None:
        """BudgetError if a step of the chunk needed more than its budget; usage: the peaks
        (contacts of the batch, rows of a world) over the chunk, from `usage`.
        """
        contacts, rows = int(usage[0]), int(usage[1])
        if contacts > self.budget.contacts * worlds:
            raise BudgetError(
                f"a physics step needed {contacts} contacts for {worlds} worlds, more than the "
                f"budget of {self.budget.contacts} a world; raise it with --max-contacts "
                f"(at least {-(-contacts // worlds)}), or max_contacts in the sweep file"
            )
        if rows > self.budget.rows:
            raise BudgetError(
                f"a physics step needed {rows} constraint rows in one world, more than the "
                f"budget of {self.budget.rows}; raise it with --max-rows (at least {rows}), "
                "or max_rows in the sweep file"
            )

    def describe(self, worlds: int) -> dict:
        return {"engine": self.name, **self.budget.as_dict(), "worlds": worlds}


PHYSICS = {"jax": JaxPhysics, "warp": WarpPhysics}

WARP_DENSE_NV_MAX = 60  # MuJoCo Warp refuses a dense Jacobian above this many dofs (its put_model)


def warp_model(mj_model):
    """`mj_model` as MuJoCo Warp takes it: a dense Jacobian above Warp's dense limit (a packed
    world of many robots) becomes the sparse one, the same constraint rows stored by row; any
    other model is returned as it is.
    """
    if mj_model.nv <= WARP_DENSE_NV_MAX or mj_model.opt.jacobian != mujoco.mjtJacobian.mjJAC_DENSE:
        return mj_model
    sparse = copy.copy(mj_model)
    sparse.opt.jacobian = mujoco.mjtJacobian.mjJAC_SPARSE
    return sparse


def physics_of(robot, config):
    """The engine object that steps `robot` under `config` (its `engine` and budgets)."""
    return PHYSICS[config.engine](robot, config)


def put_model(mj_model, impl: str = "jax"):
    """The MJX model on this process's first device (MJX's default is global device 0, which
    in a jax.distributed cluster is process 0's).
    """
    with warnings.catch_warnings():
        # The dome's flat base is one 24-gon face; only plane-convex collisions are used, which
        # read vertices, not faces.
        warnings.filterwarnings("ignore", message=".*coplanar face with more than 20")
        return mjx.put_model(mj_model, device=jax.local_devices()[0], impl=impl)


@cache
def configure_warp() -> None:
    """Warp's kernel cache in jax's compilation cache folder (its `warp/`, as the exported
    programs have `exported/`; ~/.cache/mjx-atron/warp without one), and no start-up banner.
    """
    import warp

    jax_cache = jax.config.jax_compilation_cache_dir
    where = Path(jax_cache) / "warp" if jax_cache else WARP_CACHE
    warp.config.kernel_cache_dir = str(where)
    warp.config.quiet = True
    warp.config.log_level = max(warp.config.log_level, warp.LOG_WARNING)  # no module-load lines
    with contextlib.suppress(OSError):  # a cache that cannot be made is only slower
        os.makedirs(where, exist_ok=True)
    if jax.default_backend() != "gpu":
        # warp's native library reports a missing CUDA driver on stderr as it starts; without
        # a GPU (its CPU kernels: the tests) that is expected, and not a line for the user
        with _stderr_to_devnull():
            warp.init()


@contextlib.contextmanager
def _stderr_to_devnull():
    """File descriptor 2 to /dev/null (a C library's own prints included), then back."""
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
