"""Exported programs (programs.py): the traced program's numbers, loaded by a new process, and a
stale or broken file only means tracing again.
"""

import json
import shutil
import subprocess
import sys

import jax
import numpy as np
import pytest
from cli_helpers import ROOT, command_env

from mjx_atron.batch import programs
from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot

# The shared run's program (cli_helpers.RUN: two-wheeler, 1 s periods, chunks of 3, 8 lanes),
# so that the exported one is usually compiled already; 5 trials fill a block of 8 with copies.
SCRIPT = """
import json, sys
import jax, numpy as np
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot
from mjx_atron.batch.runner import BatchRunner, pad_lanes
from mjx_atron.core.learner import stack_params, strategy_params, trial_key
from mjx_atron.core.trial import Trial, TrialConfig

def programs_of(runner):
    morph = get_robot("two-wheeler")
    params = stack_params([strategy_params("accelerated", 0.1, 0.2, morph.n_modules)] * 5)
    keys = jax.vmap(lambda i: trial_key(0, i))(np.arange(5))
    keys, params = pad_lanes(keys, params, 8)
    # committed to the device, as the runner's own are: XLA compiles uncommitted arguments apart
    keys, params = runner.put(keys, 0), runner.put(params, 0)
    init, chunk, _ = runner.programs(keys, params)
    state = init(keys, params)
    outputs = []
    for _ in range(2):
        state, record = chunk(state, params)
        outputs.append(record)
    is_key = lambda x: jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)
    leaves = jax.tree.leaves((state, outputs))
    return [np.asarray(jax.random.key_data(x) if is_key(x) else x) for x in leaves]

def runner():
    return BatchRunner(Trial(build_robot(get_robot("two-wheeler"), "realistic"),
                             TrialConfig(period_s=1.0)), 3, 8)
"""
# run in a new process: the suite's cache folder (conftest.py) holds the files written here
CHILD = """
from mjx_atron.batch import programs
from mjx_atron.batch.configure import configure
configure(cpu_devices=False)
np.savez(sys.argv[1], *programs_of(runner()))
print(json.dumps([p.loaded for p in programs._memory.values()]))
"""
namespace: dict = {}
exec(SCRIPT, namespace)


@pytest.mark.slow
def test_the_exported_program_gives_the_traced_numbers_and_a_new_process_loads_it(
    tmp_path, monkeypatch, run_program
):
    exported = namespace["runner"]()
    assert exported.exported  # the CPU's programs go through export
    got = namespace["programs_of"](exported)
    # The chunk traced by jax.jit, as on an accelerator, run from the exported init's state: the
    # chunk holds the physics step, the donated state and its PRNG keys. A traced init as well
    # would cost another compile of MJX for the settling alone (33 s of this test on a 2-core CPU).
    real = programs.compiled

    def chunk_traced(name, identity, fn, args, donate_argnums=(), *, export, **options):
        return real(name, identity, fn, args, donate_argnums, export=name == "trial-init",
                    **options)  # fmt: skip

    monkeypatch.setattr(programs, "compiled", chunk_traced)
    traced = namespace["runner"]()
    want = namespace["programs_of"](traced)
    monkeypatch.undo()
    init, chunk, _ = traced._compiled[0]
    assert isinstance(init, programs.CompiledProgram)  # exported
    assert not isinstance(chunk, programs.CompiledProgram)  # jax.jit's own
    assert len(got) == len(want) > 10
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
    # a new process loads both programs from the files (no tracing) and gets the same numbers
    child = SCRIPT + CHILD
    out = tmp_path / "child.npz"
    env = command_env()
    result = subprocess.run([sys.executable, "-c", child, out], capture_output=True, text=True,
                            cwd=ROOT, env=env, timeout=600)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.splitlines()[-1]) == [True, True]  # init and chunk
    with np.load(out) as child_out:
        assert len(child_out.files) == len(got)
        for i, g in enumerate(got):
            np.testing.assert_array_equal(child_out[f"arr_{i}"], g)


def _small_program(identity="a"):
    """A small exported program (a few lines of jax): its file and its numbers."""

    def fn(x, params):
        return {"sum": jax.numpy.cumsum(x * params["scale"]), "n": x.shape[0]}

    args = (np.arange(6, dtype=np.float32), {"scale": np.float32(1.5)})
    exp = programs.exported("test-small", identity, fn, args)
    out = exp.compile(*args)(*args)
    return exp, np.asarray(out["sum"])


@pytest.fixture
def own_folder(tmp_path, monkeypatch):
    """programs.py with its files in tmp_path and nothing in this process's memory."""
    monkeypatch.setattr(programs, "folder", lambda: tmp_path)
    monkeypatch.setattr(programs, "_memory", {})
    return tmp_path


def test_a_saved_program_is_loaded_and_another_identity_is_traced(own_folder):
    first, want = _small_program()
    assert not first.loaded
    files = list(own_folder.glob("test-small-*.exported"))
    assert len(files) == 1
    programs._memory.clear()
    again, got = _small_program()
    assert again.loaded
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(want, np.cumsum(np.arange(6) * 1.5))
    programs._memory.clear()
    other, _ = _small_program(identity="b")  # another robot or config: its own file
    assert not other.loaded
    assert len(list(own_folder.glob("test-small-*.exported"))) == 2


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty", "other program"])
def test_a_damaged_file_is_traced_again_and_rewritten(own_folder, damage):
    _, want = _small_program()
    (path,) = own_folder.glob("test-small-*.exported")
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x80\x04not a program" * 10)
    elif damage == "empty":
        path.write_bytes(b"")
    else:  # a whole file, but another program's (another identity): its key does not match
        programs._memory.clear()
        _small_program(identity="b")
        (other,) = set(own_folder.glob("test-small-*.exported")) - {path}
        shutil.copy(other, path)
    programs._memory.clear()
    exp, got = _small_program()
    assert not exp.loaded
    np.testing.assert_array_equal(got, want)
    programs._memory.clear()
    assert _small_program()[0].loaded  # rewritten whole


def test_an_unwritable_folder_only_means_tracing(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("a file where the folder should be")
    monkeypatch.setattr(programs, "folder", lambda: blocked / "exported")
    monkeypatch.setattr(programs, "_memory", {})
    exp, got = _small_program()
    assert not exp.loaded
    np.testing.assert_array_equal(got, np.cumsum(np.arange(6) * 1.5))


def test_the_key_names_what_changes_the_program():
    morph = get_robot("two-wheeler")
    a = Trial(build_robot(morph, "realistic"), TrialConfig(period_s=1.0)).fingerprint()
    assert a == Trial(build_robot(morph, "realistic"), TrialConfig(period_s=1.0)).fingerprint()
    assert a != Trial(build_robot(morph, "ussr2008"), TrialConfig(period_s=1.0)).fingerprint()
    assert a != Trial(build_robot(morph, "realistic"), TrialConfig(period_s=2.0)).fingerprint()
    x = [jax.ShapeDtypeStruct((8, 3), np.float32)]
    tree = jax.tree.structure([0])
    key = programs.program_key("p", a, x, tree, ())
    assert key == programs.program_key("p", a, x, tree, ())
    assert key != programs.program_key("q", a, x, tree, ())
    assert key != programs.program_key("p", a, [jax.ShapeDtypeStruct((9, 3), np.float32)], tree, ())
    assert key != programs.program_key("p", a, x, tree, (0,))
