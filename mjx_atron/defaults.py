"""The paper's learning period, the one default every layer shares (no jax, so the CLI reads it)."""

PERIOD_S = 7.0  # seconds a learning period lasts: the paper's 7 s
