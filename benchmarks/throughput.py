"""Batched-engine throughput against native MuJoCo: `mjx-atron bench` as a plain script.

    python benchmarks/throughput.py --robots two-wheeler,quadrupedal --batches 1,64,1024 \
        [--native-batch 256] [--cpu-batch 16] [--periods 1] [--out results.json]

The measurement lives in mjx_atron/bench.py (one implementation for the CLI and this script).
(results/throughput-*-2026-12-13.* came from this script's first version, which measured MJX
alone and named the columns physics_steps_per_s and trial_hours_per_wall_hour.)
"""

import sys

from mjx_atron.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
