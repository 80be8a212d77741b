"""The trial settings every layer shares by default (no jax, so the CLI reads them)."""

PERIOD_S = 7.0  # seconds a learning period lasts: the paper's 7 s
SETTLE_S = 2.0  # seconds the robot settles on the ground, motors still, before learning starts
MAX_SPAN_S = 600  # the longest period or settle a run or sweep file accepts, in seconds
REWARD = "3d"  # "3d": 3-D distance of the centre of mass (as in 2008); "horizontal": no height
REWARD_MODES = ("3d", "horizontal")
# How a module meets its untried actions (learner.py): "forced", every action once in a random
# order first (the paper's "evaluate all A in random order"); "untried", as the 2008 code
# (SkillQ.java): an untried action's Q is a sentinel above every reward, so the greedy choice
# picks the untried ones first (ties at random) while exploration may fire, and its first reward
# replaces the sentinel.
INITIAL_PHASES = ("forced", "untried")
REWARD_UNITS = ("m", "m/s")  # what the learner learns from: metres a period, or metres a second
