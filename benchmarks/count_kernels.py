"""Kernels a physics step launches, from a compiled chunk's optimized HLO text.

    python benchmarks/count_kernels.py CHUNK.hlo[.gz]

benchmarks/concurrency.py saves the HLO of the chunk it runs (`--hlo`). Every while loop is
listed with its trip count and the kernels its body launches (fusions, library calls, copies;
nested loops apart), then the total per physics step: the step body plus its nested loops
times their trip counts. On a GPU a small batch costs about this many launches a step.
"""

import collections
import gzip
import re
import sys

KERNEL_OPS = ("fusion", "custom-call", "copy", "dynamic-update-slice", "dynamic-slice",
              "gather", "scatter", "sort", "reduce", "convolution", "dot")  # fmt: skip


def computations(text: str) -> dict[str, list[str]]:
    comps, cur = {}, None
    for line in text.splitlines():
        m = re.match(r"^(ENTRY )?%?([\w.\-]+) .*\{$", line)
        if m:
            cur = m.group(2)
            comps[cur] = []
        elif cur and line.startswith("  "):
            comps[cur].append(line)
    return comps


def kernels(lines: list[str]) -> collections.Counter:
    n = collections.Counter()
    for line in lines:
        m = re.search(r"[\]})] ([a-z][\w\-]*)\(", line)  # the opcode after the result type
        if m and m.group(1) in KERNEL_OPS:
            n[m.group(1)] += 1
    return n


def loops(comps):
    """(parent, body, condition, trip count or None) for every while instruction."""
    out = []
    for parent, lines in comps.items():
        for line in lines:
            if " while(" in line:
                body = re.search(r"body=%?([\w.\-]+)", line).group(1)
                cond = re.search(r"condition=%?([\w.\-]+)", line).group(1)
                trip = re.search(r'"known_trip_count":\{"n":"(\d+)"', line)
                out.append((parent, body, cond, int(trip.group(1)) if trip else None))
    return out


def per_iteration(comps, body, children) -> int:
    """Kernels of one iteration of `body`, nested loops included (times their trips)."""
    total = sum(kernels(comps[body]).values())
    for child, _cond, trip in children.get(body, []):
        total += (trip or 1) * (per_iteration(comps, child, children) + 1)  # +1: condition
    return total


def main(path: str) -> None:
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        comps = computations(f.read())
    found = loops(comps)
    children = collections.defaultdict(list)
    for parent, body, cond, trip in found:
        children[parent].append((body, cond, trip))
    for parent, body, _cond, trip in found:
        k = kernels(comps[body])
        print(f"loop {body:<24} in {parent:<24} trips {trip}: {sum(k.values())} kernels "
              f"{dict(k)}; with nested loops {per_iteration(comps, body, children)}")  # fmt: skip
    outer = max(found, key=lambda x: x[3] or 0)
    print(
        f"physics step (the {outer[3]}-trip loop): {per_iteration(comps, outer[1], children)} "
        "kernel launches, loop conditions included"
    )


if __name__ == "__main__":
    main(sys.argv[1])
