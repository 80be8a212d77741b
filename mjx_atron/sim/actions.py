"""The three actions as motor commands (HomeStop, and Right/LeftRotate in step with the clock),
and controllers (one action per active module) as integer codes and letters.

Written against an array module `xp` (numpy or jax.numpy) so the native-MuJoCo reference and the
batched MJX engine run the very same rules.
"""

from __future__ import annotations

import math

import numpy as np

from mjx_atron.sim.model import MOTOR_KV, MOTOR_SPEED, MOTOR_TORQUE

N_ACTIONS = 3
HOME_STOP, RIGHT_ROTATE, LEFT_ROTATE = 0, 1, 2
ACTION_NAMES = ("HomeStop", "RightRotate", "LeftRotate")
ACTION_LETTERS = "SRL"  # a controller's letters, e.g. "SRL": HomeStop, RightRotate, LeftRotate

TURN = 2 * math.pi
AHEAD_LIMIT = TURN / 8  # further ahead of the rhythm than this: brake and wait
BEHIND_LIMIT = TURN / 4  # further behind than this: give up and go home by the shortest path
HOLD_GAIN = 4.0  # 1/s: speed command per radian of error when holding or returning home


def direction(xp, action):
    """+1 LeftRotate (counter-clockwise about the module axis), -1 RightRotate, 0 HomeStop."""
    return xp.where(action == LEFT_ROTATE, 1.0, xp.where(action == RIGHT_ROTATE, -1.0, 0.0))


def period_base(xp, q):
    """The home angle (a multiple of a turn) nearest to each joint at the start of a period."""
    return TURN * xp.round(q / TURN)


def go_to(xp, target, q):
    return xp.clip(HOLD_GAIN * (target - q), -MOTOR_SPEED, MOTOR_SPEED)


def wrap(xp, angle):
    return (angle + math.pi) % TURN - math.pi


def motor_command(xp, action, q, elapsed, period_s, base, gave_up):
    """Speed command (rad/s) for each joint, and the updated give-up flags.

    action, q, base, gave_up: (M,); elapsed: seconds since the period began (scalar).
    HomeStop turns home by the shortest path and holds. A rotation follows the target phase
    elapsed/period of one full turn at full motor speed, braking while more than 1/8 turn ahead;
    once more than 1/4 turn behind it gives up and returns home by the shortest path for the rest
    of the period; having completed its turn it holds there.
    """
    s = direction(xp, action)
    rotating = action != HOME_STOP
    progress = s * (q - base)
    lag = TURN * xp.minimum(elapsed / period_s, 1.0) - progress
    gave_up = xp.logical_or(gave_up, xp.logical_and(rotating, lag > BEHIND_LIMIT))
    done = progress >= TURN
    home = go_to(xp, q + wrap(xp, -q), q)
    run = xp.where(lag < -AHEAD_LIMIT, 0.0, s * MOTOR_SPEED)
    run = xp.where(done, go_to(xp, base + s * TURN, q), run)
    cmd = xp.where(xp.logical_and(rotating, xp.logical_not(gave_up)), run, home)
    return cmd, gave_up


def servo_ctrl(xp, omega_cmd, qvel, kv=MOTOR_KV):
    """Velocity-servo control, clipped so the motor force kv (ctrl - qvel) is within its torque
    (kv: the servo's gain, the robot's preset.motor_kv).
    """
    slack = MOTOR_TORQUE / kv
    return xp.clip(omega_cmd, qvel - slack, qvel + slack)


# -- controllers as codes: one action per active module, first module highest ----------------

def letters_to_code(letters: str) -> int:
    """Integer code of a controller written as letters, e.g. "SRL" -> 5 (first letter high)."""
    code = 0
    for ch in letters.upper():
        if ch not in ACTION_LETTERS:
            raise ValueError(f"controller {letters!r}: letters must be S, R or L")
        code = code * N_ACTIONS + ACTION_LETTERS.index(ch)
    return code
def codes_to_digits(codes, n_active: int) -> np.ndarray:
    """Actions (..., n_active) of integer codes (...), first active module first."""
    codes = np.asarray(codes, dtype=np.int64)
    powers = N_ACTIONS ** np.arange(n_active - 1, -1, -1, dtype=np.int64)
    return (codes[..., None] // powers) % N_ACTIONS
def digits_to_codes(digits) -> np.ndarray:
    """Integer codes (...) of actions (..., n_active), first active module first: the inverse of
    codes_to_digits.
    """
    digits = np.asarray(digits, dtype=np.int64)
    powers = N_ACTIONS ** np.arange(digits.shape[-1] - 1, -1, -1, dtype=np.int64)
    return digits @ powers
def code_to_letters(code, n_active: int):
    """Letters of a code (str), or of an array of codes (array of str), e.g. (5, 3) -> "SRL"."""
    digits = codes_to_digits(code, n_active)
    table = np.array(list(ACTION_LETTERS))
    if digits.ndim == 1:
        return "".join(table[digits])
    flat = digits.reshape(-1, n_active)
    out = np.array(["".join(table[d]) for d in flat], dtype=f"<U{max(n_active, 1)}")
    return out.reshape(digits.shape[:-1])
