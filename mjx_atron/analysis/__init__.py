"""Analysis of run folders: statistics and the report."""
