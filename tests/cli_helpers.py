"""Running the mjx-atron command in a real subprocess (or, for commands that stop at a check,
its main() in this process), and checking its one-line errors.
"""

import contextlib
import fcntl
import io
import json
import os
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

from mjx_atron.cli import main

ROOT = Path(__file__).resolve().parent.parent
# one CPU device per process: the environment of the one-process references and of each
# process of a test cluster
ONE_DEVICE = {"XLA_FLAGS": "--xla_force_host_platform_device_count=1"}
# The suite's shared run: four blocks of 8 lanes (26 trials), 1 s periods, 4 chunks of 3 periods
# per block. Tests that need a program but not these exact trials use its settings (two-wheeler,
# 1 s periods, chunks of 3, 8 lanes), so that they load it from the compilation cache.
RUN = ["run", "--robot", "two-wheeler", "--trials", "26", "--minutes", "0.2", "--period", "1",
       "--chunk", "3", "--quiet"]  # fmt: skip
# first on a subprocess's path: a `warp` that fails to import (tests/without_warp/warp)
WITHOUT_WARP = ROOT / "tests" / "without_warp"


def command_env(warp: bool = False, **extra) -> dict:
    """The environment of a test's mjx-atron subprocess: this checkout on the path and, unless
    warp=True, warp-lang hidden, as on a CPU user's machine (setup.sh installs it only beside
    a GPU; the test venv has it for the warp engine's tests). Importing MJX with warp-lang
    present also defines MuJoCo Warp's kernels, seconds per command.
    """
    path = str(ROOT) if warp else os.pathsep.join([str(WITHOUT_WARP), str(ROOT)])
    return dict(os.environ, PYTHONPATH=path, PYTHONWARNINGS="ignore", **extra)


def cli(*args, cwd=None, warp=False, **env_extra):
    """Run `python -m mjx_atron ARGS` from this checkout (warp-lang hidden unless warp=True:
    command_env); returns the CompletedProcess.
    """
    env = command_env(warp, **env_extra)
    t = time.perf_counter()
    result = subprocess.run(
        [sys.executable, "-m", "mjx_atron", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=900,
    )
    log_time(args, time.perf_counter() - t)
    return result


def cli_inline(*args, cwd=None):
    """`mjx-atron ARGS` as main(ARGS) in this process, its stdout and stderr captured: for the
    commands that end at a check or read a few files (no jit, no signals, no cluster), without a
    new interpreter's ~5 s of imports. An exception main() lets out fails the test, as a
    traceback would. The environment variables main() sets are put back.
    """
    saved = {k: os.environ.get(k) for k in ("XLA_FLAGS", "MUJOCO_GL")}
    out, err = io.StringIO(), io.StringIO()
    t = time.perf_counter()
    try:
        with (
            contextlib.chdir(cwd or os.getcwd()),
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
            warnings.catch_warnings(),
        ):
            warnings.simplefilter("ignore")
            try:
                code = main([str(a) for a in args])
            except SystemExit as e:  # --help, --version
                code = e.code
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    log_time(["(in process)", *args], time.perf_counter() - t)
    return subprocess.CompletedProcess(["mjx-atron", *map(str, args)], code, out.getvalue(),
                                       err.getvalue())  # fmt: skip


def log_time(args, seconds: float) -> None:
    """One timing line per command: which test, what, how long (where a slow test spends its
    time: `benchmarks/test_times.py FILE` sums them up).
    """
    test = os.environ.get("PYTEST_CURRENT_TEST", "").rsplit(" ", 1)[0]
    append_time_line({"test": test, "args": [str(a) for a in args], "s": round(seconds, 2)})


def append_time_line(line: dict) -> None:
    """With MJX_ATRON_TEST_TIMES=FILE, append `line` to FILE as one JSON line (this file's
    commands and conftest.py's test spans share it).
    """
    path = os.environ.get("MJX_ATRON_TEST_TIMES")
    if path:
        with open(path, "a") as f:
            f.write(json.dumps(line) + "\n")


def assert_usage_error(result, *words):
    """Exit code 2, no traceback, one line on stderr holding every word."""
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, result.stderr
    for w in words:
        assert w in lines[0], lines[0]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def cluster(args, n: int, scheduler: str | None = None):
    """The same command as n processes of one jax.distributed cluster; their CompletedProcesses.
    scheduler None: joined with --coordinator/--processes/--process-id; "slurm" or "ompi": no
    flags, each process in the environment that srun / mpirun (Open MPI 4) gives its tasks.
    """
    port = free_port()
    env = command_env(**ONE_DEVICE)
    flags = lambda i: ["--coordinator", f"localhost:{port}", "--processes", str(n),  # noqa: E731
                       "--process-id", str(i)]  # fmt: skip
    task_env = {
        None: lambda i: {},
        "slurm": lambda i: {"SLURM_JOB_ID": "4242", "SLURM_STEP_NODELIST": "localhost",
                            "SLURM_NTASKS": str(n), "SLURM_PROCID": str(i),
                            "SLURM_LOCALID": str(i)},
        "ompi": lambda i: {"OMPI_MCA_orte_hnp_uri": "4096.0;tcp://127.0.0.1:1",
                           "OMPI_COMM_WORLD_SIZE": str(n), "OMPI_COMM_WORLD_RANK": str(i),
                           "OMPI_COMM_WORLD_LOCAL_RANK": str(i)},
    }[scheduler]  # fmt: skip
    if scheduler is not None:
        env["JAX_COORDINATOR_PORT"] = str(port)  # (jax's detection would hash the job id)
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "mjx_atron", *map(str, args),
             *(flags(i) if scheduler is None else [])],
            env=dict(env, **task_env(i)),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )  # fmt: skip
        for i in range(n)
    ]
    t = time.perf_counter()
    out = []
    for p in procs:
        stdout, stderr = p.communicate(timeout=900)
        out.append(subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr))
    log_time([*args, f"x{n} processes"], time.perf_counter() - t)
    return out


def shared_folder(name: str = "") -> Path:
    """A folder of this session's, shared by every xdist worker: beside the programs in the
    session's compilation cache (tests/conftest.py), for what is made once and only read after.
    """
    folder = Path(os.environ["MJX_ATRON_CACHE_DIR"]) / "tests-once" / name
    folder.mkdir(parents=True, exist_ok=True)
    return folder


@contextlib.contextmanager
def once_per_cache(name: str):
    """Yields True to the first caller of this session's cache folder (every xdist worker and
    subprocess shares it), False to the others, who wait until the first one's block is done:
    two workers that need the same program do not compile it at once, each on half the CPU.
    """
    folder = shared_folder()
    done = folder / f"{name}.done"
    with open(folder / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released as the file closes
        first = not done.exists()
        yield first
        if first:
            done.touch()
