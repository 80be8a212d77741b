"""Programs traced once per machine: exported (jax.export) to the cache folder and loaded back.

Tracing MJX's step into a trial's init and chunk programs takes ~9 s of every process on a CPU,
even when XLA's compilation cache has the executable. On the CPU the programs are therefore
exported once (StableHLO plus their pytree structure) to `<compilation cache>/exported/` and a
later process loads them instead of tracing. Every CPU process runs the loaded program, also the
one that exported it, so a result never depends on whether the file was there; the exported
program gives the numbers of the traced one (tests/batch/test_programs.py). On an accelerator, where
tracing is a small share of a long run, programs are traced as before.

A file's name is a hash of everything its program depends on: the caller's identity of the
function (robot, config, chunk), the argument shapes, the package's source, the jax, jaxlib,
mujoco and mujoco-mjx versions and the jax settings that change tracing. A missing, stale or
unreadable file means tracing again, never an error. The files are pickles, read only from the
user's own cache folder (as jax's cache of executables).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import re
import sys
import tempfile
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import jax
import jaxlib
from jax import export

from mjx_atron.batch.provenance import source_digest

FORMAT = 1  # of the files; a change makes every old file a miss
SUFFIX = ".exported"


def exported_on(platform: str) -> bool:
    """Whether programs of this platform go through export (the CPU only, see the docstring)."""
    return platform == "cpu" and os.environ.get("MJX_ATRON_EXPORT", "1") != "0"


def folder() -> Path | None:
    """Where exported programs are kept: beside jax's compilation cache (None: not on disk)."""
    cache = jax.config.jax_compilation_cache_dir
    return Path(cache) / "exported" if cache else None


@functools.cache
def _versions() -> tuple[str, ...]:
    def version(dist):
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "-"

    return (jax.__version__, jaxlib.__version__, version("mujoco"), version("mujoco-mjx"),
            sys.version.split()[0], source_digest())  # fmt: skip


def _tracing_context() -> tuple:
    """What changes the traced program besides the function and its arguments."""
    names = ("jax_enable_x64", "jax_default_matmul_precision", "jax_threefry_partitionable",
             "jax_default_prng_impl", "jax_numpy_dtype_promotion",
             "jax_numpy_rank_promotion")  # fmt: skip
    return tuple(str(getattr(jax.config, n, None)) for n in names)


def _spec(x) -> jax.ShapeDtypeStruct:
    return jax.ShapeDtypeStruct(x.shape, x.dtype)


def program_key(name: str, identity: str, leaves, in_tree, donate) -> str:
    """The hash naming one program's file (see the module docstring)."""
    shapes = [(tuple(x.shape), str(x.dtype)) for x in leaves]
    parts = (FORMAT, name, identity, shapes, tuple(donate), _versions(), _tracing_context(),
             jax.default_backend())  # fmt: skip
    # The structure's repr less the object addresses in it (MJX's Contact holds arrays shown so);
    # what they hide is compared when a file is loaded (`_load`).
    tree = re.sub(r" at 0x[0-9a-fA-F]+", "", str(in_tree))
    return hashlib.sha256(repr((parts, tree)).encode()).hexdigest()[:32]


@dataclass
class Exported:
    """A program exported with flat arguments, and the pytree structure around it."""

    name: str
    exported: export.Exported
    in_tree: object
    out_tree: object
    donate_leaves: tuple[int, ...]
    loaded: bool  # read from a file (else traced in this process)

    def out_specs(self):
        """The outputs' shapes and dtypes, as a pytree of jax.ShapeDtypeStruct."""
        return jax.tree.unflatten(self.out_tree, [_spec(a) for a in self.exported.out_avals])

    def compile(self, *args) -> CompiledProgram:
        """Compile for the devices of args (arrays or ShapeDtypeStructs with a sharding)."""
        leaves, tree = jax.tree.flatten(args)
        if tree != self.in_tree:
            raise ValueError(f"arguments of another structure than the program's: {tree}")

        def call(*flat):
            return self.exported.call(*flat)

        # named after the program: jax's cache files are then jit_trial_init-..., not jit_call-...
        call.__name__ = call.__qualname__ = self.name.replace("-", "_")
        call = jax.jit(call, donate_argnums=self.donate_leaves)
        return CompiledProgram(call.lower(*leaves).compile(), self.out_tree)


class CompiledProgram:
    """A compiled exported program that takes and returns pytrees (as a jax Compiled does)."""

    def __init__(self, compiled, out_tree):
        self.compiled, self.out_tree = compiled, out_tree

    def __call__(self, *args):
        return jax.tree.unflatten(self.out_tree, self.compiled(*jax.tree.leaves(args)))

    def memory_analysis(self):
        return self.compiled.memory_analysis()


_memory: dict[str, Exported] = {}  # this process's programs, by key


def compiled(name: str, identity: str, fn, args, donate_argnums=(), *, export: bool,
             compiler_options: dict | None = None):  # fmt: skip
    """(program, output specs) of fn(*args), compiled for the devices of args: through export
    (`exported`) when `export`, else traced by jax.jit as usual. The one place a caller's
    programs take one road or the other (callers pass `exported_on(their platform)`).

    identity: what, besides the arguments' shapes, fixes the program fn traces to (a robot and
    config's fingerprint, a chunk length), so that two programs never share a file.
    """
    if export:
        exp = exported(name, identity, fn, args, donate_argnums)
        return exp.compile(*args), exp.out_specs()
    jitted = jax.jit(fn, donate_argnums=donate_argnums, compiler_options=compiler_options or None)
    program = jitted.lower(*args).compile()
    return program, program.out_info  # (the lowering's outputs: no second trace of fn)


def exported(name: str, identity: str, fn, args, donate_argnums=()) -> Exported:
    """fn(*args) exported (args: arrays or ShapeDtypeStructs), from the cache folder if it holds
    the program, else traced, saved there (if writable) and read back from the saved bytes.
    """
    leaves, in_tree = jax.tree.flatten(args)
    specs = [_spec(x) for x in leaves]
    donate = tuple(i for a in donate_argnums for i in _leaf_range(args, a))
    key = program_key(name, identity, specs, in_tree, donate)
    if key in _memory:
        return _memory[key]
    where = folder()
    path = where / f"{name}-{key}{SUFFIX}" if where else None
    program = _load(name, path, key, in_tree, donate) if path else None
    if program is None:
        program = _export(name, fn, specs, in_tree, donate, key, path)
    _memory[key] = program
    return program


def _leaf_range(args, argnum: int) -> range:
    start = sum(len(jax.tree.leaves(a)) for a in args[:argnum])
    return range(start, start + len(jax.tree.leaves(args[argnum])))


def _load(name: str, path: Path, key: str, in_tree, donate) -> Exported | None:
    try:
        record = pickle.loads(path.read_bytes())
        if record["format"] != FORMAT or record["key"] != key or record["in_tree"] != in_tree:
            return None
        exp = export.deserialize(bytearray(record["exported"]))
        return Exported(name, exp, in_tree, record["out_tree"], donate, loaded=True)
    except Exception:  # missing, truncated, written by another version: trace it again
        return None


def _export(name: str, fn, specs, in_tree, donate, key, path: Path | None) -> Exported:
    traced = {}

    def flat(*leaves):
        out, traced["out_tree"] = jax.tree.flatten(fn(*jax.tree.unflatten(in_tree, leaves)))
        return out

    data = export.export(jax.jit(flat))(*specs).serialize()
    out_tree = traced["out_tree"]
    record = {"format": FORMAT, "key": key, "in_tree": in_tree, "out_tree": out_tree,
              "exported": bytes(data)}  # fmt: skip
    if path is not None:
        _save(path, pickle.dumps(record))
    # run what a later process will load: the program deserialized from its bytes
    return Exported(name, export.deserialize(data), in_tree, out_tree, donate, loaded=False)


def _save(path: Path, payload: bytes) -> None:
    """Write atomically (a reader sees the whole file or none); a cache that cannot be written
    (read-only, full) is only slower.
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(payload)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError:
        pass
