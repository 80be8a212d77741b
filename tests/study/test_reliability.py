"""Runs that survive SIGKILL, numbers that do not depend on batch, chunk, device or process
count, and output folders that are never lost: real subprocesses and real files.
"""

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import threading
import time
import tomllib

import numpy as np
import pytest
from cli_helpers import (
    ONE_DEVICE,
    ROOT,
    RUN,
    assert_usage_error,
    cli,
    cli_inline,
    cluster,
    command_env,
    once_per_cache,
    shared_folder,
)
from run_checks import assert_same_runs

from mjx_atron.batch import stopping
from mjx_atron.batch.configure import MAX_CPU_DEVICES
from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim.morphology import get_robot
from mjx_atron.study.group import execute_group
from mjx_atron.study.results import ARRAYS, RunWriter, load_run
from mjx_atron.study.run import Bar
from mjx_atron.study.spec import TrialSpec, parse_sweep
from mjx_atron.study.sweep import execute_sweep


@pytest.fixture(scope="session")
def reference(run_program):
    """An uninterrupted run on one device (the CLI's default is one CPU device per core): made
    once for every worker of the session (the tests only read it).
    """
    out = shared_folder("reference") / "run"
    with once_per_cache("reference-run") as first:
        if first:
            shutil.rmtree(out, ignore_errors=True)  # a first try that failed half-way
            r = cli(*RUN, "--out", out, **ONE_DEVICE)
            assert r.returncode == 0, r.stderr
    return out


def start(out, *extra):
    env = command_env()
    return subprocess.Popen(
        [sys.executable, "-m", "mjx_atron", *RUN, "--out", str(out), *extra],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def block_periods_done(out) -> int:
    try:
        blocks = json.loads((out / "manifest.json").read_text())["blocks"]
    except (OSError, ValueError):
        return 0
    return sum(v["periods_done"] for v in blocks.values())


@pytest.mark.slow
def test_sigkill_at_random_moments_then_resume_gives_the_same_results(reference, tmp_path):
    ref = reference
    out = tmp_path / "run"
    rng = np.random.default_rng(7)
    total = 4 * 12  # blocks x periods
    # the CLI's CPU devices each finish a chunk of 3 periods at once: progress jumps a round
    round_ = 3 * min(MAX_CPU_DEVICES, os.cpu_count() or 1)
    # one kill during start-up, then kills at random points of progress, each a random few
    # milliseconds after the chunk that reached it (so inside writes as well as physics); the
    # last a whole round before the end, which a kill a few milliseconds late cannot miss
    targets = [None] + sorted(rng.integers(1, total - round_, size=4).tolist())
    seen = []
    for i, target in enumerate(targets):
        p = start(out, *(["--resume"] if i else []))
        if target is None:
            time.sleep(rng.uniform(0.5, 3.0))
        else:
            while block_periods_done(out) < target and p.poll() is None:
                time.sleep(0.02)
            time.sleep(rng.uniform(0.0, 0.2))
        assert p.poll() is None, f"the run ended before the kill at {target}: {p.stderr.read()}"
        p.send_signal(signal.SIGKILL)
        p.wait()
        seen.append(block_periods_done(out))
    t = time.perf_counter()
    r = cli(*RUN, "--out", out, "--resume")
    print(f"kill targets {targets}, block-periods done at each kill {seen}, "
          f"final resume {time.perf_counter() - t:.1f} s")  # fmt: skip
    assert r.returncode == 0, r.stderr
    # kills landed at several points, some mid-physics
    assert len(set(seen)) >= 3 and any(0 < n < total for n in seen), seen
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and not (out / "chunks").exists()
    assert_same_runs(ref, out)


@pytest.mark.slow
def test_sigterm_stops_after_the_chunk_in_flight_then_resume_completes(reference, tmp_path):
    ref = reference
    out = tmp_path / "run"
    p = start(out)
    while block_periods_done(out) < 3 and p.poll() is None:
        time.sleep(0.02)
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=300) == 128 + signal.SIGTERM
    err = p.stderr.read().strip()
    assert "stopped on request (SIGTERM) after" in err and "--resume" in err, err
    assert len(err.splitlines()) == 1, err
    done = block_periods_done(out)
    assert 3 <= done < 4 * 12, done
    manifest = json.loads((out / "manifest.json").read_text())
    assert all(v["periods_done"] % 3 == 0 for v in manifest["blocks"].values())  # whole chunks
    started = json.loads((out / "run.json").read_text())
    assert "resumes" not in started
    r = cli(*RUN, "--out", out, "--resume")
    assert r.returncode == 0, r.stderr
    assert_same_runs(ref, out)
    meta = json.loads((out / "run.json").read_text())  # the start's machine, and the resume's
    assert meta["environment"] == started["environment"]
    (resumed,) = meta["resumes"]
    trial_periods = sum(v["periods_done"] * (8 if int(b) < 3 else 2)
                        for b, v in manifest["blocks"].items())  # fmt: skip
    assert resumed["trial_periods_done"] == trial_periods > 0
    assert resumed["environment"]["device"] == started["environment"]["device"]
    # both calls timed: the stopped one up to its last chunk, the resume the rest
    stopped, last = meta["calls"]
    assert stopped["trial_periods"] == trial_periods
    assert stopped["trial_periods"] + last["trial_periods"] == 26 * 12
    assert stopped["wall_s"] > 0 and last["wall_s"] > 0 and meta["untimed_trial_periods"] == 0


@pytest.mark.slow
def test_a_run_over_two_processes_gives_the_run_folder_of_one_process(reference, tmp_path):
    """`run` end to end over a cluster: 26 trials in blocks of 8 (0 and 2 to process 0, 1 and 3
    to process 1), joined into one ordinary run folder; process 0 alone prints the summary, and
    its steps/s is the cluster's (every part's steps over the slowest part's chunk time).
    """
    one = reference  # the same command in one process on one device
    two = tmp_path / "two"
    results = cluster([*RUN, "--out", two], 2)
    for r in results:
        assert r.returncode == 0, r.stderr
    assert_same_runs(one, two, trials=True)
    run = load_run(two)
    assert run.meta["status"] == "complete" and run.meta["processes"] == 2
    assert not (two / "parts").exists()
    timing = run.meta["timing"]
    parts = timing["per_process"]
    assert [t["process"] for t in parts] == [0, 1]
    assert [t["physics_steps"] for t in parts] == [16 * 2400, 10 * 2400]  # 12 periods of 200 steps
    slowest = max(t["physics_steps"] / t["steps_per_s"] for t in parts)
    assert timing["steps_per_s"] == pytest.approx(timing["physics_steps"] / slowest)
    assert f"{timing['steps_per_s']:,.0f} physics steps/s" in results[0].stdout
    assert results[1].stdout == ""


@pytest.mark.slow
@pytest.mark.parametrize("scheduler,n", [("slurm", 2), ("ompi", 3)])
def test_a_scheduler_job_joins_its_cluster_without_flags(reference, tmp_path, scheduler, n):
    """Under srun or mpirun every task finds the process count, its id and the coordinator in
    the scheduler's environment (jax.distributed's detection): the run of one process.
    """
    one = reference
    many = tmp_path / "many"
    results = cluster([*RUN, "--out", many], n, scheduler)
    for r in results:
        assert r.returncode == 0, r.stderr
    assert_same_runs(one, many, trials=True)
    meta = load_run(many).meta
    assert meta["processes"] == n
    assert [t["process"] for t in meta["timing"]["per_process"]] == list(range(n))


def test_sigterm_outside_a_run_ends_the_command_at_once(tmp_path):
    """Only a run's chunk loop defers SIGTERM; a landscape (or a report) dies as by default."""
    env = command_env()
    p = subprocess.Popen([sys.executable, "-m", "mjx_atron", "landscape", "two-wheeler", "--out",
                          str(tmp_path / "land")], env=env, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)  # fmt: skip
    time.sleep(3.0)
    assert p.poll() is None
    t = time.perf_counter()
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=60) == -signal.SIGTERM
    assert time.perf_counter() - t < 5.0


@pytest.mark.slow
def test_resume_refuses_other_settings_and_complete_runs(reference, tmp_path):
    ref = reference
    assert_usage_error(cli_inline(*RUN, "--out", ref, "--resume"), "already complete")
    out = tmp_path / "run"
    p = start(out)
    deadline = time.time() + 300
    while not (out / "manifest.json").is_file() and time.time() < deadline:
        time.sleep(0.2)
    p.send_signal(signal.SIGKILL)
    p.wait()
    other = [a if a != "0.2" else "0.25" for a in RUN]
    assert_usage_error(cli_inline(*other, "--out", out, "--resume"), "minutes=0.2", "same settings")
    assert (out / "manifest.json").is_file()  # nothing was touched


@pytest.mark.slow
def test_existing_folder_is_kept_unless_force(reference, tmp_path):
    ref = reference
    before = (ref / "reward.npy").read_bytes()
    assert_usage_error(cli_inline(*RUN, "--out", ref), "already exists", "--resume")
    assert (ref / "reward.npy").read_bytes() == before
    stranger = tmp_path / "mine"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("precious")
    assert_usage_error(cli_inline(*RUN, "--out", stranger, "--force"), "not a run or sweep folder")
    assert (stranger / "notes.txt").read_text() == "precious"


@pytest.mark.slow
def test_force_replaces_a_run_folder(reference, tmp_path):
    ref = reference
    out = tmp_path / "run"
    r = cli_inline(*RUN[:4], "2", *RUN[5:], "--out", out)  # a smaller run there first
    assert r.returncode == 0, r.stderr
    r = cli_inline(*RUN, "--out", out, "--force")
    assert r.returncode == 0, r.stderr
    assert_same_runs(ref, out)
    # one killed before its run.json (only trials.csv there) is a run folder to --force too
    early = tmp_path / "early"
    early.mkdir()
    shutil.copy(ref / "trials.csv", early)
    r = cli_inline(*RUN, "--out", early, "--force")
    assert r.returncode == 0, r.stderr
    assert_same_runs(ref, early)


def _limit_file_size():
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a too-big write fails with EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))  # run.json fits, a checkpoint not


@pytest.mark.slow
def test_full_disk_is_a_one_line_error_and_keeps_what_was_written(reference, tmp_path):
    ref = reference
    out = tmp_path / "run"
    env = command_env()
    r = subprocess.run(
        [sys.executable, "-m", "mjx_atron", *RUN, "--out", str(out)],
        env=env, capture_output=True, text=True, preexec_fn=_limit_file_size, timeout=600,
    )  # fmt: skip
    assert_usage_error(r, "cannot write", str(out), "--resume")
    assert json.loads((out / "run.json").read_text())["status"] == "running"
    r = cli(*RUN, "--out", out, "--resume")  # room again: it finishes, as if never stopped
    assert r.returncode == 0, r.stderr
    assert_same_runs(ref, out)


def test_a_sweep_folder_write_that_fails_is_a_one_line_error(tmp_path):
    """A sweep whose first file cannot be written: one line, and no half-made folder left."""
    out = tmp_path / "sweep"
    env = command_env()

    def tiny_files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (64, 64))  # no sweep file is that short

    r = subprocess.run(
        [sys.executable, "-m", "mjx_atron", "sweep", str(ROOT / "sweeps/quick.toml"), "--out",
         str(out), "--quiet"],
        env=env, capture_output=True, text=True, preexec_fn=tiny_files, timeout=300,
    )  # fmt: skip
    assert_usage_error(r, "cannot write", str(out / "sweep.toml"), "nothing was run")
    assert not out.exists()  # nothing half-made is left to block the same command again


def test_unwritable_output_is_a_one_line_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert_usage_error(cli(*RUN, "--out", blocker / "run"), "is a file, not a folder", str(blocker))


def _group(tmp_path, name, specs, chunk):
    out = tmp_path / name
    execute_group(out, get_robot("two-wheeler"), "realistic", TrialConfig(period_s=1.0),
                  specs, 6, chunk, {}, Bar(0, False, ""))  # fmt: skip
    return load_run(out)


def spec(cell_strategy, index):
    return TrialSpec(index, "two-wheeler", cell_strategy, 0.1, 0.2, 3)


@pytest.mark.slow
def test_a_trial_does_not_depend_on_its_batch_neighbours_or_the_chunk_size(tmp_path, run_program):
    alone = _group(tmp_path, "alone", [spec("accelerated", 4)], 2)
    mixed_specs = [spec("normal", i) for i in range(3)] + [spec("accelerated", i) for i in range(9)]
    mixed = _group(tmp_path, "mixed", mixed_specs, 2)  # trial 4 at block 0 lane 7 here
    rechunked = _group(tmp_path, "rechunked", [spec("accelerated", 4)], 3)
    for name in ARRAYS:
        a = getattr(alone, name)[0]
        np.testing.assert_array_equal(a, getattr(mixed, name)[7], err_msg=name)
        np.testing.assert_array_equal(a, getattr(rechunked, name)[0], err_msg=name)
    # the neighbours are real, different trials
    assert not np.array_equal(mixed.action[7], mixed.action[8])


@pytest.mark.slow
def test_results_do_not_depend_on_the_number_of_devices(reference, tmp_path):
    """Two CPU devices give the one-device numbers, from one compile that both devices load;
    four devices then load that compile too (the cache key names the machine, not the devices).
    """
    ref = reference
    cache = tmp_path / "cache"

    def programs():
        return sorted(f.name.split("-")[0] for f in cache.iterdir() if "-" in f.name)

    for devices in (2, 4):
        out = tmp_path / f"run{devices}"
        r = cli(*RUN, "--out", out, XLA_FLAGS=f"--xla_force_host_platform_device_count={devices}",
                MJX_ATRON_CACHE_DIR=str(cache))  # fmt: skip
        assert r.returncode == 0, r.stderr
        names = programs()
        # one XLA executable per program, and one exported program each (programs.py): the
        # second command, another process with 4 devices, loads the files of the first
        assert names.count("jit_trial_init") == 1 and names.count("jit_trial_chunk") == 1, names
        exported = sorted(f.name.rsplit("-", 1)[0] for f in (cache / "exported").iterdir())
        assert exported == ["trial-chunk", "trial-init"], exported
        meta = json.loads((out / "run.json").read_text())
        assert meta["environment"]["device_count"] == devices  # 4 blocks dealt out to them
        assert_same_runs(ref, out)
    assert json.loads((ref / "run.json").read_text())["environment"]["device_count"] == 1


# two groups: the realistic one is RUN's program (the same robot, period, chunk and lanes), the
# ussr2008 one its own (10 ms steps: a period has half the steps)
SWEEP = """
name = "tiny"
minutes = 0.1
period_s = 1.0
chunk_periods = 3
seed = 5

[[grid]]
robots = ["two-wheeler"]
physics = ["realistic", "ussr2008"]
strategies = ["accelerated"]
trials = 2
"""


@pytest.fixture(scope="session")
def sweep_reference(run_program, ussr2008_run_program):
    """SWEEP run uninterrupted by the CLI: its folder, made once for every worker."""
    ref = shared_folder("sweep-reference") / "ref"
    with once_per_cache("sweep-reference") as first:
        if first:
            shutil.rmtree(ref, ignore_errors=True)
            sweep = ref.parent / "tiny.toml"
            sweep.write_text(SWEEP)
            r = cli("sweep", sweep, "--out", ref, "--quiet")
            assert r.returncode == 0, r.stderr
    return ref


@pytest.mark.slow
def test_a_killed_sweep_resumes_keeping_its_complete_groups(sweep_reference, tmp_path):
    ref = sweep_reference
    sweep = tmp_path / "tiny.toml"
    sweep.write_text(SWEEP)
    out = tmp_path / "out"
    env = command_env()
    p = subprocess.Popen(
        [sys.executable, "-m", "mjx_atron", "sweep", str(sweep), "--out", str(out), "--quiet"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip

    def first_group_done():
        try:
            groups = json.loads((out / "sweep.json").read_text())["groups"]
        except (OSError, ValueError):
            return False
        return any(g["status"] == "complete" for g in groups.values())

    deadline = time.time() + 600
    while not first_group_done() and p.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert p.poll() is None, "the sweep ended before it could be killed"
    p.send_signal(signal.SIGKILL)
    p.wait()
    kept = next(g for g, v in json.loads((out / "sweep.json").read_text())["groups"].items()
                if v["status"] == "complete")  # fmt: skip
    before = (out / "groups" / kept / "reward.npy").stat().st_mtime_ns
    # as if the kill had come after the group finished but before sweep.json said so
    manifest = json.loads((out / "sweep.json").read_text())
    manifest["groups"][kept]["status"] = "pending"
    (out / "sweep.json").write_text(json.dumps(manifest))
    # and the next group as if the kill had come just after its folder was made, before its
    # run.json (a window the kill above can land in): resume starts that group afresh
    (other,) = set(manifest["groups"]) - {kept}
    shutil.rmtree(out / "groups" / other, ignore_errors=True)
    (out / "groups" / other).mkdir()
    shutil.copy(ref / "groups" / other / "trials.csv", out / "groups" / other)
    (out / "groups" / other / ".modules.csv.tmp").write_text("index,na")
    sweep.write_text(SWEEP.replace("seed = 5", "seed = 6"))
    assert_usage_error(cli("sweep", sweep, "--out", out, "--resume"), "different sweep file")
    sweep.write_text(SWEEP)
    r = cli("sweep", sweep, "--out", out, "--resume", "--quiet")
    assert r.returncode == 0, r.stderr
    assert (out / "groups" / kept / "reward.npy").stat().st_mtime_ns == before  # not rerun
    (resumed,) = json.loads((out / "sweep.json").read_text())["resumes"]
    assert resumed["command"] == f"mjx-atron sweep {sweep} --out {out} --resume --quiet"
    assert resumed["environment"]["platform"] == "cpu"
    for group in json.loads((ref / "sweep.json").read_text())["groups"]:
        assert_same_runs(ref / "groups" / group, out / "groups" / group)
    # killed before even its sweep.json was written (sweep.toml and cells.csv come first)
    early = tmp_path / "early"
    early.mkdir()
    for name in ("sweep.toml", "cells.csv"):
        shutil.copy(ref / name, early)
    r = cli("sweep", sweep, "--out", early, "--resume", "--quiet")
    assert r.returncode == 0, r.stderr
    for group in json.loads((ref / "sweep.json").read_text())["groups"]:
        assert_same_runs(ref / "groups" / group, early / "groups" / group)


@pytest.mark.slow
def test_sigterm_in_a_groups_last_chunk_or_its_join_lets_it_finish_then_the_sweep_stops(
    sweep_reference, tmp_path, monkeypatch
):
    """In-process, with real signals: the sweep's loop defers SIGTERM throughout (a run's chunk
    loop inside it keeps the request), so one in a group's last chunk or while its chunks are
    joined leaves that group complete, not for the next call to join, and stops the sweep
    between groups; the resumes give the uninterrupted sweep's numbers.
    """
    assert threading.current_thread() is threading.main_thread()  # SIGTERM is caught here
    ref = sweep_reference
    sweep = parse_sweep(tomllib.loads(SWEEP), "tiny.toml")
    out = tmp_path / "out"
    real_add, real_finish = RunWriter.add_chunk, RunWriter.finish

    def add_then_term(self, *args):  # SIGTERM as the group's last chunk is written
        real_add(self, *args)
        if self.trial_periods_done() == self.n_trials * self.n_periods:
            signal.raise_signal(signal.SIGTERM)

    monkeypatch.setattr(RunWriter, "add_chunk", add_then_term)
    with pytest.raises(stopping.StopRequested, match="after 1 of 2 groups were complete"):
        execute_sweep(sweep, out, SWEEP, progress=False)
    monkeypatch.undo()
    groups = json.loads((out / "sweep.json").read_text())["groups"]
    first, second = groups  # realistic, then ussr2008
    assert groups[first]["status"] == "complete" and groups[second]["status"] == "pending"
    meta = json.loads((out / "groups" / first / "run.json").read_text())
    assert meta["status"] == "complete" and meta["layout"] == "arrays"
    assert meta["timing"]["steps_per_s"] > 0 and meta["timing"]["physics_steps"] > 0
    assert not (out / "groups" / second / "run.json").exists()

    def term_then_finish(self, *args, **kwargs):  # SIGTERM as the chunks are joined
        signal.raise_signal(signal.SIGTERM)
        real_finish(self, *args, **kwargs)

    monkeypatch.setattr(RunWriter, "finish", term_then_finish)
    execute_sweep(sweep, out, SWEEP, progress=False, resume=True)  # the last group: complete
    monkeypatch.undo()
    assert json.loads((out / "sweep.json").read_text())["status"] == "complete"
    for group in groups:
        assert_same_runs(ref / "groups" / group, out / "groups" / group)

    # killed between a group's last chunk and its join (SIGKILL, or a SIGTERM before this fix):
    # the resume joins it without running a period, and says it has no rate of its own
    out = tmp_path / "unjoined"

    def die(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(RunWriter, "finish", die)
    with pytest.raises(KeyboardInterrupt):
        execute_sweep(sweep, out, SWEEP, progress=False)
    monkeypatch.undo()
    assert json.loads((out / "groups" / first / "run.json").read_text())["status"] == "running"
    execute_sweep(sweep, out, SWEEP, progress=False, resume=True)

    def no_nan(name):
        raise AssertionError(f"{name} in strict JSON")

    manifest = json.loads((out / "sweep.json").read_text(), parse_constant=no_nan)
    timing = json.loads((out / "groups" / first / "run.json").read_text(), parse_constant=no_nan)[
        "timing"
    ]
    assert timing["physics_steps"] == 0 and timing["resumed_from_trial_periods"] == 2 * 6
    assert timing["steps_per_s"] is None and timing["compile_s"] is None
    assert manifest["groups"][first]["steps_per_s"] is None
    assert manifest["groups"][second]["steps_per_s"] > 0
    for group in groups:
        assert_same_runs(ref / "groups" / group, out / "groups" / group)


@pytest.mark.slow
def test_a_killed_landscape_resumes_to_the_uninterrupted_one(tmp_path, landscape_program):
    """SIGKILL after its first checkpoint, then `landscape --resume`: the same landscape.csv."""
    # the program of tests/test_landscape.py (batch 8: 4 batches of 27 runs, so 3 are left to
    # run after the first checkpoint, some seconds for the kill to land in)
    land = ["landscape", "two-wheeler", "--periods", "2", "--repeats", "1", "--batch", "8"]
    ref, out = tmp_path / "ref", tmp_path / "land"
    assert cli(*land, "--out", ref).returncode == 0
    env = command_env()
    p = subprocess.Popen([sys.executable, "-m", "mjx_atron", *land, "--out", str(out)], env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    partial, deadline = out / "landscape.partial.npz", time.time() + 300
    while not partial.is_file() and p.poll() is None and time.time() < deadline:
        time.sleep(0.02)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert partial.is_file() and not (out / "landscape.csv").exists()
    assert_usage_error(cli(*land, "--out", out), "already exists", "--resume")
    assert_usage_error(cli(*land, "--seed", "2", "--out", out, "--resume"),
                       "seed", "it has", "seed=1")  # fmt: skip
    assert_usage_error(cli(*land, "--warmup", "3", "--out", out, "--resume"),
                       "runs, warmup differ: it has no warmup")  # fmt: skip
    assert_usage_error(cli(*land, "--warmup", "0", "--out", out, "--resume"), "warmup must be > 0")
    r = cli(*land, "--out", out, "--resume")
    assert r.returncode == 0, r.stderr
    assert "continuing from landscape.partial.npz" in r.stdout and " over 2 calls; " in r.stdout
    assert json.loads((out / "landscape.json").read_text())["calls"] == 2
    assert (out / "landscape.csv").read_text() == (ref / "landscape.csv").read_text()
    assert not partial.exists()
    assert_usage_error(cli(*land, "--out", out, "--resume"), "holds no unfinished landscape")
