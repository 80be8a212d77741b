"""The trial settings every layer shares by default (no jax, so the CLI reads them)."""

PERIOD_S = 7.0  # seconds a learning period lasts: the paper's 7 s
SETTLE_S = 2.0  # seconds the robot settles on the ground, motors still, before learning starts
REWARD = "3d"  # "3d": 3-D distance of the centre of mass (as in 2008); "horizontal": no height
REWARD_MODES = ("3d", "horizontal")
