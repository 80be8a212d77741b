"""Section 8's ALPHA x EPSILON maps: converged share, median convergence time and velocity share
per setting of one robot and strategy, wide CIs hatched and the paper's setting outlined.

The grid is categorical: one row per ALPHA, one column per EPSILON, each tick labelled with its
value. A share's 95% CI (converged: Wilson; velocity: bootstrap of the mean) is wide when wider
than WIDE_SHARE; a median time's (bootstrap) when wider than WIDE_TIME of the median; a cell with
a value but no CI (fewer than two trials) is wide too. Every artist that marks a cell carries a
gid (PAPER_GID, WIDE_GID, GOOD_GID), and ``marks`` reads the cells back from them.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from mjx_atron.analysis.report.groups import HOLD_PERIODS, Group
from mjx_atron.analysis.report.settings_region import (
    PAPER_SETTING,
    best_and_good,
    is_paper_setting,
)
from mjx_atron.study.ground_truth import safe_name

DPI = 100
WIDE_SHARE = 0.25  # a share's 95% CI wider than this (25 percentage points) is wide
WIDE_TIME = 0.5  # a median time's 95% CI wider than this fraction of the median is wide
PAPER_GID, WIDE_GID, GOOD_GID = "paper-setting", "wide-ci", "within-ci-of-best"
PANELS = ("converged", "median_time", "velocity_share")


@dataclass
class Panel:
    """One map: a value per cell (ALPHA row, EPSILON column), its CI, which CIs are wide, and
    why the map is empty where it is.
    """

    key: str
    title: str
    value: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    wide: np.ndarray
    absent: str = ""


@dataclass
class SettingsGrid:
    """The three maps of one robot and strategy over its ALPHA x EPSILON cells."""

    alphas: list[float]
    epsilons: list[float]
    panels: list[Panel]
    paper: tuple[int, int] | None  # (row, column) of the paper's setting; None: not on the grid
    good: np.ndarray | None = None  # velocity share within its CI of the robot's best


def _get(row: dict, key: str, scale: float = 1.0) -> float:
    v = row.get(key)
    return float(v) * scale if v is not None and math.isfinite(float(v)) else np.nan


def wide_share(value, lo, hi) -> np.ndarray:
    """A share's CI is wide: wider than WIDE_SHARE, or missing where there is a value."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(value) & ~((hi - lo) <= WIDE_SHARE)


def wide_time(value, lo, hi) -> np.ndarray:
    """A median time's CI is wide: wider than WIDE_TIME of the median, or missing."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(value) & ~((hi - lo) <= WIDE_TIME * value)


def settings_grid(g: Group, cells: list[dict], window: str) -> SettingsGrid:
    """The maps of one robot's cells of one strategy (one row each per ALPHA, EPSILON)."""
    alphas = sorted({c["alpha"] for c in cells})
    epsilons = sorted({c["epsilon"] for c in cells})
    shape = (len(alphas), len(epsilons))
    at = {(c["alpha"], c["epsilon"]): c for c in cells}

    def grid(key, scale=1.0):
        out = np.full(shape, np.nan)
        for (a, e), c in at.items():
            out[alphas.index(a), epsilons.index(e)] = _get(c, key, scale)
        return out

    no_land = "" if g.land is not None else f"no landscape for {g.robot} ({g.physics}): " + (
        g.land_note or "none was read or computed")
    conv = [grid(k) for k in ("converged_fraction", "converged_ci_lo", "converged_ci_hi")]
    med = [grid(k, 1 / 60) for k in ("convergence_s_median", "convergence_s_median_ci_lo",
                                     "convergence_s_median_ci_hi")]  # fmt: skip
    share = [grid(k) for k in ("velocity_share", "velocity_share_ci_lo", "velocity_share_ci_hi")]
    no_conv = "" if np.isfinite(med[0]).any() else "no trial converged in any setting"
    panels = [
        Panel("converged", f"(a) trials converged (first entry held {HOLD_PERIODS} periods)",
              *conv, wide_share(*conv), no_land),
        Panel("median_time", "(b) median time to converge (min), converged trials",
              *med, wide_time(*med), no_land or no_conv),
        Panel("velocity_share", f"(c) velocity over {window} / best-known gait",
              *share, wide_share(*share), no_land),
    ]  # fmt: skip
    for p in panels:
        if not p.absent and not np.isfinite(p.value).any():
            p.absent = "no value in any setting"
    paper = next(((alphas.index(a), epsilons.index(e)) for a, e in at
                  if is_paper_setting((a, e))), None)  # fmt: skip
    good = np.zeros(shape, bool)
    if not no_land:
        _, ok = best_and_good(at, sorted(at))
        for a, e in ok:
            good[alphas.index(a), epsilons.index(e)] = True
    return SettingsGrid(alphas, epsilons, panels, paper, good)


def _cell_text(key: str, v: float) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{100 * v:.0f}%" if key == "converged" else f"{v:.3g}" if key == "median_time" \
        else f"{v:.2f}"


def draw_settings_grid(grid: SettingsGrid, title: str) -> Figure:
    """The three maps side by side: a colour and a number per cell, hatched where its CI is
    wide, the paper's setting outlined, and on (c) a triangle where the share is within its CI
    of the robot's best; an empty map says why it is empty.
    """
    na, ne = len(grid.alphas), len(grid.epsilons)
    w = max(4.2, 0.5 * ne + 1.6)
    fig = Figure(figsize=(3 * w, max(3.6, 0.55 * na + 2.4)), dpi=DPI)
    axes = fig.subplots(1, 3, squeeze=False)[0]
    font = 8 if max(na, ne) <= 6 else 7
    for ax, p in zip(axes, grid.panels, strict=True):
        ax.set_title("\n".join(textwrap.wrap(p.title, 44)), fontsize=9)
        if p.absent:
            ax.text(0.5, 0.5, "\n".join(textwrap.wrap(p.absent, 40)), ha="center", va="center",
                    fontsize=9, transform=ax.transAxes, wrap=True)  # fmt: skip
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        top = max(1.0, float(np.nanmax(p.value)))  # (shares: 0 to 1, or more where they are)
        longest = float(np.nanmax(p.value))
        im = ax.imshow(p.value, origin="lower", aspect="auto", vmin=0,
                       vmax=None if p.key == "median_time" else top,
                       cmap="magma_r" if p.key == "median_time" else "viridis")  # fmt: skip
        fig.colorbar(im, ax=ax, fraction=0.05, pad=0.03)
        ax.set_xticks(range(ne), [f"{e:g}" for e in grid.epsilons], fontsize=8)
        ax.set_yticks(range(na), [f"{a:g}" for a in grid.alphas], fontsize=8)
        ax.set_xlabel("EPSILON")
        ax.set_ylabel("ALPHA")
        for i in range(na):
            for j in range(ne):
                v = p.value[i, j]
                dark = v > 0.45 * longest if p.key == "median_time" else v < 0.6 * top
                ax.text(j, i, _cell_text(p.key, v), ha="center", va="center", fontsize=font,
                        color="0.35" if not math.isfinite(v) else "white" if dark else "black")
                if p.wide[i, j]:
                    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="//",
                                           edgecolor="0.8", lw=0, gid=WIDE_GID))  # fmt: skip
                if p.key == "velocity_share" and grid.good is not None and grid.good[i, j]:
                    ax.plot(j + 0.33, i + 0.3, marker="^", ms=5, color="white", mec="black",
                            mew=0.6, gid=GOOD_GID)  # fmt: skip
        if grid.paper is not None:
            i, j = grid.paper
            ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="#ff2a2a",
                                   lw=2.6, gid=PAPER_GID))  # fmt: skip
        ax.set_xlim(-0.5, ne - 0.5)
        ax.set_ylim(-0.5, na - 0.5)
    a, e = PAPER_SETTING
    legend = (f"red outline: the paper's ALPHA {a:g}, EPSILON {e:g}; hatched: 95% CI wide "
              f"(shares: wider than {100 * WIDE_SHARE:.0f} points; time: wider than "
              f"{100 * WIDE_TIME:.0f}% of the median; or no CI); triangle on (c): within its CI "
              "of the robot's best setting")  # fmt: skip
    fig.suptitle("\n".join([title, *textwrap.wrap(legend, int(34 * w))]), fontsize=9)
    fig.tight_layout()
    return fig


def marks(fig: Figure) -> dict:
    """What the maps mark, read from the drawn artists: per map ("converged", "median_time",
    "velocity_share", in order), the (row, column) of the paper's outline, the hatched cells and
    the triangles; an empty map has none.
    """
    out = {}
    for key, ax in zip(PANELS, fig.axes[: len(PANELS)], strict=True):  # (colorbars come after)
        out[key] = {"paper": None, "hatched": [], "within_best": []}
        for patch in ax.patches:
            x, y = patch.get_xy()
            rc = [int(round(y + 0.5)), int(round(x + 0.5))]
            if patch.get_gid() == PAPER_GID:
                out[key]["paper"] = rc
            elif patch.get_gid() == WIDE_GID:
                out[key]["hatched"].append(rc)
        for line in ax.lines:
            if line.get_gid() == GOOD_GID:
                x, y = line.get_xdata()[0], line.get_ydata()[0]
                out[key]["within_best"].append([int(round(y)), int(round(x))])
        out[key]["hatched"].sort()
        out[key]["within_best"].sort()
    return out


def fig_settings_grid(g: Group, strategy: str, cells: list[dict], window: str,
                      out_dir: Path) -> tuple[str, SettingsGrid, dict]:  # fmt: skip
    """Draw and save one robot and strategy's maps; (file name, the grid, its marks)."""
    grid = settings_grid(g, cells, window)
    fig = draw_settings_grid(grid, f"{g.robot} ({g.physics}), {strategy}: ALPHA x EPSILON")
    name = f"s8-alpha-epsilon-{safe_name(g.name)}-{strategy}.png"
    fig.savefig(out_dir / name, dpi=DPI)
    return name, grid, marks(fig)
