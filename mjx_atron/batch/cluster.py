"""Runs over several processes or hosts (jax.distributed): blocks dealt out, parts merged.

Every process runs the same command with its own --process-id. The trials of a group are cut
into the blocks of `lanes` that a one-process run would use; block b goes to process
b % processes, which runs its blocks as an ordinary run folder, GROUP/parts/pNNN (resumable
like any run). When all parts are complete, process 0 joins them in trial order into GROUP
itself and deletes parts/. Each block is the same one-device program on the same trials in
the same lanes as in a one-process run, so the numbers are identical whatever the number of
processes (tests/study/test_distributed.py). The run folder must be on a file system that every
host sees (one machine, or NFS and the like).
"""

from __future__ import annotations

from dataclasses import dataclass

BARRIER_TIMEOUT_S = 7 * 24 * 3600  # a part may run for days; a dead process is jax's to report
_counter = {"n": 0}


@dataclass(frozen=True)
class Cluster:
    coordinator: str  # host:port of process 0
    processes: int
    process_id: int


# What a batch scheduler sets in every task of a job of several tasks (as jax.distributed's own
# cluster detection reads them): SLURM (srun), Open MPI (mpirun), a Kubernetes indexed Job.
SCHEDULERS = {
    "SLURM": ("SLURM_NTASKS", ("SLURM_JOB_ID", "SLURM_STEP_NODELIST", "SLURM_PROCID",
                               "SLURM_LOCALID")),
    "Open MPI": ("OMPI_COMM_WORLD_SIZE", ("OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_LOCAL_RANK")),
    "Kubernetes": ("JOB_COMPLETION_INDEX", ("KUBERNETES_SERVICE_HOST",)),
}  # fmt: skip


def scheduler_job(environ=None) -> str | None:
    """The batch scheduler whose job of several processes this process is a task of (its name),
    or None: a lone process, or a job of one task.
    """
    import os

    env = os.environ if environ is None else environ
    for name, (count, others) in SCHEDULERS.items():
        if count in env and all(v in env for v in others):
            if name == "Kubernetes" or int(env[count] or 1) > 1:
                return name
    return None


def initialize(cluster: Cluster | None, timeout_s: int = 300) -> None:
    """Join the jax.distributed cluster (before anything else touches jax): the one `cluster`
    names, or (None) the one jax.distributed detects from the batch scheduler's environment.
    """
    import jax

    if cluster is None:
        jax.distributed.initialize(initialization_timeout=timeout_s)
    else:
        jax.distributed.initialize(
            cluster.coordinator,
            num_processes=cluster.processes,
            process_id=cluster.process_id,
            initialization_timeout=timeout_s,
        )
    # constants (the MJX model, index arrays) go to this process's own first device, not to
    # global device 0, which belongs to process 0
    jax.config.update("jax_default_device", jax.local_devices()[0])


def process_count() -> int:
    import jax

    return jax.process_count()


def is_leader() -> bool:
    import jax

    return jax.process_index() == 0


def _client():
    from jax._src import distributed  # the coordination service's key-value store and barriers

    return distributed.global_state.client


def barrier(what: str) -> None:
    """Wait until every process gets here (a no-op in a one-process run)."""
    if process_count() == 1:
        return
    _counter["n"] += 1  # every process passes the same barriers in the same order
    _client().wait_at_barrier(f"mjx-atron/{_counter['n']}/{what}", BARRIER_TIMEOUT_S * 1000)


def agree_min(what: str, value: int) -> int:
    """The smallest of every process's value."""
    import jax

    if process_count() == 1:
        return value
    _counter["n"] += 1
    key = f"mjx-atron/{_counter['n']}/{what}"
    _client().key_value_set(f"{key}/{jax.process_index()}", str(int(value)))
    get = _client().blocking_key_value_get
    return min(int(get(f"{key}/{i}", BARRIER_TIMEOUT_S * 1000)) for i in range(process_count()))


