"""configure(): the one place that sets jax and MJX up for this package (the CLI calls it first).

It sets the persistent compilation cache, one jax CPU device per core (at most MAX_CPU_DEVICES),
and, for the jax and MJX versions this package pins, the two changes it makes to their private
internals: CPU cache keys that name the machine rather than the device (`cpu_cache_key`) and
MJX's constraint solver with fixed-trip loops off the CPU (`solver_loop`). On other versions
those two are left out with a warning: programs then compile per CPU device, and the jax
engine's solver syncs with the host on a GPU, which is slower, never wrong. Nothing here runs
at import time; a library user who does not call configure() gets jax and MJX as they are.
"""

from __future__ import annotations

import os
import warnings
from importlib import metadata
from pathlib import Path

from mjx_atron.batch import cpu_cache_key, solver_loop  # (jax and MJX: the CLI imports this late)

# The versions whose private functions cpu_cache_key and solver_loop replace.
PATCHED_VERSIONS = {"jax": "0.11.2", "mujoco-mjx": "3.17.0"}
MAX_CPU_DEVICES = 4
CACHE_ENV = "MJX_ATRON_CACHE_DIR"  # the cache folder ("off": none); the one documented variable
DEFAULT_CACHE = Path.home() / ".cache" / "mjx-atron" / "jax"


def configure(cpu_devices: bool = True, cache: bool = True) -> None:
    """Set jax and MJX up: call before the first trial (and, for cpu_devices, before jax
    starts its backends). Calling it again does nothing more.
    """
    if cpu_devices:
        use_every_cpu_core()
    if cache:
        enable_compilation_cache()
    if versions_match():

        cpu_cache_key.share_cpu_programs_between_devices()
        solver_loop.install()
    else:
        found = {name: _version(name) for name in PATCHED_VERSIONS}
        warnings.warn(
            f"mjx-atron was made for {PATCHED_VERSIONS}, found {found}: CPU programs compile per "
            "device and MJX's jax solver keeps its own loop (slower, not wrong)",
            stacklevel=2,
        )


def versions_match() -> bool:
    return all(_version(name) == want for name, want in PATCHED_VERSIONS.items())


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "-"


def cache_folder() -> Path | None:
    """The compilation cache folder: MJX_ATRON_CACHE_DIR, else ~/.cache/mjx-atron/jax; None
    when it is "off".
    """
    where = os.environ.get(CACHE_ENV, str(DEFAULT_CACHE))
    return None if where == "off" else Path(where)


def enable_compilation_cache() -> None:
    """Jax's persistent compilation cache: a robot's program compiles once per machine (warp's
    kernel cache goes beside it: sim/physics.py).
    """
    import jax

    where = cache_folder()
    if where is None:
        return
    jax.config.update("jax_compilation_cache_dir", str(where))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def use_every_cpu_core() -> None:
    """One jax CPU device per core (before jax starts), unless XLA_FLAGS already says how many.

    Blocks are dealt out to devices and each runs the same one-device program, so results are
    bit-identical whatever the device count (tests/study/test_reliability.py), and a CPU run
    uses every core (the devices share one compile: `cpu_cache_key`). At most MAX_CPU_DEVICES:
    on a many-core host dozens of first-time compiles would cost more than they save. GPU runs
    are unaffected.
    """
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" not in flags:
        n = min(MAX_CPU_DEVICES, os.cpu_count() or 1)
        os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={n}".strip()
