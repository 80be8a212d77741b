"""Where the test suite's time goes: sums up a MJX_ATRON_TEST_TIMES log.

    MJX_ATRON_TEST_TIMES=/tmp/t.jsonl MJX_ATRON_CACHE_DIR=$(mktemp -d) .venv/bin/python -m pytest -q
    .venv/bin/python benchmarks/test_times.py /tmp/t.jsonl [--cache THAT_DIR] [--top 25]

The log holds one line per test (worker and wall-clock span, tests/conftest.py) and one per
command a test ran (tests/cli_helpers.py). Printed: each worker's busy time and when it went idle;
the slowest tests with their commands; the seconds per subcommand; and with --cache, every big
program in jax's compilation cache (written as its compile ended) beside the tests running then,
i.e. which tests compile which programs.
"""

import argparse
import json
from collections import defaultdict
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("--cache", help="the suite's compilation cache folder (MJX_ATRON_CACHE_DIR)")
    ap.add_argument("--top", type=int, default=25, help="how many tests to list")
    ap.add_argument("--min-kb", type=int, default=200, help="the smallest program listed")
    a = ap.parse_args()
    lines = [json.loads(ln) for ln in open(a.log) if ln.strip()]
    spans = [ln for ln in lines if "worker" in ln]
    commands = [ln for ln in lines if "args" in ln]
    t0 = min((s["start"] for s in spans), default=0.0)
    end = max((s["end"] for s in spans), default=t0)
    print(f"{len(spans)} tests in {end - t0:.0f} s")
    for w in sorted({s["worker"] for s in spans}):
        mine = [s for s in spans if s["worker"] == w]
        busy = sum(s["end"] - s["start"] for s in mine)
        last = max(s["end"] for s in mine) - t0
        print(f"  {w}: {len(mine)} tests, busy {busy:.0f} s, done at {last:.0f} s")

    per_test = defaultdict(list)
    for c in commands:
        per_test[c["test"]].append(c)
    took = {s["test"]: s["end"] - s["start"] for s in spans}
    ranked = sorted(took, key=lambda t: -took[t])
    print("\nslowest tests (wall, their commands' seconds):")
    for test in ranked[: a.top]:
        cmds = per_test.get(test, [])  # (both logs name a test by its node id)
        print(f"{took[test]:7.1f} s  {test}")
        for c in cmds:
            print(f"          {c['s']:6.1f} s  {' '.join(c['args'])[:100]}")

    per_command = defaultdict(float)
    for c in commands:
        per_command[c["args"][0] if c["args"] else "-"] += c["s"]
    print(f"\n{sum(c['s'] for c in commands):.0f} s in {len(commands)} commands; per subcommand:")
    for cmd, s in sorted(per_command.items(), key=lambda kv: -kv[1]):
        print(f"  {cmd:<12} {s:7.1f} s")

    if a.cache:
        print("\nbig programs compiled, when (s from the start), and the tests running then:")
        files = [p for p in Path(a.cache).glob("*-cache") if p.stat().st_size > a.min_kb * 1024]
        for p in sorted(files, key=lambda p: p.stat().st_mtime):
            t = p.stat().st_mtime
            running = [s["test"].split("::")[-1][:60] for s in spans if s["start"] <= t <= s["end"]]
            name = p.name.rsplit("-", 2)[0]
            print(f"  {t - t0:6.0f} s  {name:<16} {p.stat().st_size // 1024:5d} kB  {running}")


if __name__ == "__main__":
    main()
