"""A `warp` that fails to import: first on a test subprocess's path, it makes the subprocess a
machine without warp-lang (a CPU user's install: setup.sh adds warp-lang only beside a GPU), so
importing MJX skips MuJoCo Warp's kernel definitions (seconds per command). Commands that test
the warp engine run without it (cli_helpers.command_env(warp=True)).
"""

raise ImportError("warp-lang is left out of this test's subprocess (tests/without_warp)")
