"""Studies: sweep files, the group driver, run folders, landscapes, benchmarks."""
