"""The report's figures: matplotlib PNGs written into the report folder, named by section.

Each ``fig_*`` draws one figure and returns its file name: the 9x9 velocity map with learned
paths (the paper's Fig. 2b), the ranked landscape, reward traces (Fig. 2c/d), mean velocity over
time (Fig. 3), velocity per robot and strategy (Fig. 4) and the velocities of held controllers
against the landscape (the ALPHA x EPSILON maps are heatmaps.py's).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib import patheffects as pe
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from mjx_atron.analysis import stats as an
from mjx_atron.analysis.report.groups import (
    HELD_PERIODS,
    HOLD_PERIODS,
    MAX_BLIP,
    Group,
    robot_order,
    strategy_order,
)
from mjx_atron.analysis.report.numbers import mean_sd
from mjx_atron.study.ground_truth import safe_name

DPI = 100
COLOURS = {"random": "#7f7f7f", "normal": "#1f77b4", "accelerated": "#d62728"}
PAIR_ORDER = ("LL", "SL", "RL", "RS", "SS", "LS", "LR", "SR", "RR")  # the paper's Fig. 2b axes
RULE = f"convergence: first entry into the optimal set held {HOLD_PERIODS} periods (the paper's)"


def _figure(w: float, h: float, nrows: int = 1, ncols: int = 1, **kw):
    fig = Figure(figsize=(w, h), dpi=DPI)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _save(fig, out_dir: Path, name: str) -> str:
    fig.savefig(out_dir / name, dpi=DPI)
    return name


def _map_rc(letters: str) -> tuple[int, int]:
    """A 4-active controller's (row, column) on the 9x9 map."""
    return PAIR_ORDER.index(letters[0] + letters[2]), PAIR_ORDER.index(letters[1] + letters[3])


def _outline():
    return [pe.withStroke(linewidth=2.5, foreground="black")]


def fig_velocity_map(g: Group, paths: dict, out_dir: Path) -> str:
    """The paper's Fig. 2b: a 9x9 map of the 4-active controllers with learned paths."""
    land = g.land
    lookup = dict(zip(land.controllers, land.mean_velocity, strict=True))
    grid = np.full((9, 9), np.nan)
    for c, v in lookup.items():
        r, col = _map_rc(c)
        grid[r, col] = v
    fig, axes = _figure(9.0, 7.6)
    ax = axes[0, 0]
    im = ax.imshow(grid, cmap="viridis", origin="upper", aspect="equal")
    fig.colorbar(im, ax=ax, label="landscape velocity (m/s)", shrink=0.85)
    ax.set_xticks(range(9), PAIR_ORDER)
    ax.set_yticks(range(9), PAIR_ORDER)
    n = g.active_names
    ax.set_xlabel(f"actions of active modules 2 and 4 ({n[1]}, {n[3]})")
    ax.set_ylabel(f"actions of active modules 1 and 3 ({n[0]}, {n[2]})")
    for c in land.optimal_letters:
        r, col = _map_rc(c)
        ax.plot(col, r, marker="*", color="white", markersize=15, mec="black", zorder=3)
    offsets = [(-0.17, -0.17), (0.17, 0.17), (-0.17, 0.17), (0.17, -0.17)]
    styles = ["-", "--"]
    handles = []
    j = 0
    for strategy, trials in paths.items():
        colour = {"normal": "#ffffff", "accelerated": "#ff3030"}.get(strategy, "#ffa500")
        for si, (r, states) in enumerate(trials):
            if not states:
                continue
            dx, dy = offsets[j % len(offsets)]
            j += 1
            pts = [(_map_rc(s)[1] + dx, _map_rc(s)[0] + dy) for s in states]
            for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:], strict=True):
                a = ax.annotate(
                    "",
                    xy=(x1, y1),
                    xytext=(x0, y0),
                    arrowprops=dict(
                        arrowstyle="-|>",
                        color=colour,
                        lw=2.2,
                        ls=styles[si % 2],
                        shrinkA=3,
                        shrinkB=3,
                        mutation_scale=16,
                    ),
                    zorder=4,
                )
                a.arrow_patch.set_path_effects([pe.withStroke(linewidth=4, foreground="black")])
            ax.plot(*pts[0], "o", color=colour, mec="black", ms=8, zorder=5)
            ax.plot(*pts[-1], "s", color=colour, mec="black", ms=8, zorder=5)
            t = g.trials[r]
            conv = (
                f"converged {t['convergence_time_s'] / 60:.1f} min"
                if t["converged"]
                else "not converged"
            )
            (h,) = ax.plot(
                [],
                [],
                color=colour,
                ls=styles[si % 2],
                lw=2.2,
                path_effects=[pe.withStroke(linewidth=4, foreground="black")],
                label=f"{strategy} trial {t['index']} (cell {t['cell']}): {conv}",
            )
            handles.append(h)
    if handles:
        ax.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.09),
            ncol=2,
            fontsize=9,
            facecolor="#dddddd",
        )
    ax.set_title(
        f"{g.robot} ({g.physics}): velocity of every controller, preferred-controller paths\n"
        f"stars: optimal set; circle: first controller after start, square: last\n{RULE}"
    )
    fig.tight_layout()
    return _save(fig, out_dir, f"s3-map-{safe_name(g.name)}.png")


def fig_ranked(g: Group, main: dict, out_dir: Path) -> str:
    """The landscape ranked by velocity, with where each strategy's trials ended."""
    land = g.land
    order = land.order()
    n = len(order)
    fig, axes = _figure(max(8.0, min(14.0, 3 + 0.32 * n)), 5.2)
    ax = axes[0, 0]
    x = np.arange(n)
    colours = np.where(land.optimal[order], "#e0a800", "#9bb7d4")
    if n <= 120:
        ax.bar(
            x,
            land.mean_velocity[order],
            yerr=land.std_velocity[order],
            color=colours,
            ecolor="#555",
            capsize=2 if n <= 40 else 0,
            width=0.8,
        )
    else:
        ax.plot(x, land.mean_velocity[order], color="#1f4e79", lw=1)
        ax.fill_between(
            x,
            (land.mean_velocity - land.std_velocity)[order],
            (land.mean_velocity + land.std_velocity)[order],
            alpha=0.3,
        )
        n_opt = int(land.optimal.sum())
        ax.axvspan(-0.5, n_opt - 0.5, color="#e0a800", alpha=0.3)
    rank = {land.controllers[i]: k for k, i in enumerate(order)}
    top = float(np.nanmax(land.mean_velocity + land.std_velocity))
    span = top - min(0.0, float(np.nanmin(land.mean_velocity)))
    for si, (strategy, rows) in enumerate(main.items()):
        counts: dict[str, int] = {}
        for r in rows:
            c = g.trials[r]["final_controller"]
            if c is not None and c in rank:
                counts[c] = counts.get(c, 0) + 1
        if not counts:
            continue
        xs = [rank[c] for c in counts]
        ys = [top + span * (0.06 + 0.07 * si)] * len(xs)
        ax.scatter(
            xs,
            ys,
            s=[30 + 25 * v for v in counts.values()],
            color=COLOURS.get(strategy),
            marker="v",
            label=f"{strategy}: final controllers ({len(rows)} trials)",
            zorder=3,
            edgecolors="black",
            linewidths=0.5,
        )
        for xx, yy, v in zip(xs, ys, counts.values(), strict=True):
            if v > 1:
                ax.annotate(
                    str(v), (xx, yy), xytext=(6, -3), textcoords="offset points", fontsize=8
                )
    ax.set_ylim(top=top + span * 0.35)
    if n <= 81:
        ax.set_xticks(
            x,
            [land.controllers[i] for i in order],
            rotation=90,
            fontsize=8 if n <= 30 else 6,
            family="monospace",
        )
    else:
        ax.set_xlabel("controllers, fastest first")
    ax.set_ylabel("landscape velocity (m/s), mean ± sd")
    handles, _ = ax.get_legend_handles_labels()
    handles = [Patch(color="#e0a800", label=f"optimal set ({int(land.optimal.sum())})")] + handles
    ax.legend(handles=handles, fontsize=8, loc="upper right")
    how = "all" if land.enumerated else "a sample of"
    ax.set_title(
        f"{g.robot} ({g.physics}): {how} {n} of {land.space} controllers, fastest first; "
        f"active modules {', '.join(g.active_names)}",
        fontsize=10,
    )
    fig.tight_layout()
    return _save(fig, out_dir, f"s3-ranked-{safe_name(g.name)}.png")


def fig_traces(g: Group, picks: dict, out_dir: Path) -> str:
    """The paper's Fig. 2c/d: reward per period of typical trials, landscape velocity as steps."""
    fig, axes = _figure(12.5, 3.0 * len(picks) + 0.6, nrows=len(picks), ncols=1, sharex=True)
    t_min = (np.arange(g.n_periods) + 1) * g.period_s / 60.0
    v = g.run.velocity
    for ax, (strategy, r) in zip(axes[:, 0], picks.items(), strict=True):
        t = g.trials[r]
        start = t["start_period"]
        ax.plot(
            t_min,
            v[r],
            ".-",
            color=COLOURS.get(strategy, "k"),
            lw=0.6,
            ms=3,
            label="velocity per period (reward / period)",
        )
        if g.land is not None and g.codes is not None and g.codes.shape[1] > start:
            cens = an.censor_blips(g.codes[r, start:], MAX_BLIP)
            expected = g.land.velocity_of(cens)
            ax.step(
                t_min[start:],
                expected,
                where="post",
                color="black",
                lw=1.6,
                label="landscape velocity of the preferred controller (censored)",
            )
            for p, _, b, _s in t["transitions"]:
                ax.annotate(
                    an.code_to_letters(b, g.k),
                    (t_min[p], float(g.land.velocity_of(b))),
                    xytext=(2, 4),
                    textcoords="offset points",
                    fontsize=7,
                    family="monospace",
                )
            ax.annotate(
                t["initial_controller"],
                (t_min[start], float(expected[0])),
                xytext=(2, 4),
                textcoords="offset points",
                fontsize=7,
                family="monospace",
            )
        if start:  # (a trial shorter than the initial phase is shaded to its end)
            ax.axvspan(0, t_min[min(start, len(t_min)) - 1], color="#dddddd", alpha=0.6,
                       label="initial phase")  # fmt: skip
        if t["converged"]:
            ax.axvline(
                t["convergence_time_s"] / 60,
                color="#2ca02c",
                ls="--",
                lw=1.2,
                label=f"converged ({t['convergence_time_s'] / 60:.1f} min, first entry held "
                f"{HOLD_PERIODS} periods)",
            )
        conv = (
            "not converged"
            if not t["converged"]
            else f"converged at {t['convergence_time_s']:.0f} s"
        ) + ("; in the optimal set at the end" if t["converged_at_end"] else "")
        ax.set_title(
            f"{strategy}, trial {t['index']} (cell {t['cell']}): {conv}, "
            + (f"final controller {t['final_controller']}" if t["final_controller"] is not None
               else "still in the initial phase"),  # fmt: skip
            fontsize=10,
        )
        ax.set_ylabel("velocity (m/s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    axes[-1, 0].set_xlabel("time (min)")
    fig.suptitle(f"{g.robot} ({g.physics}): reward traces of the median-convergence trials; "
                 f"{RULE}", fontsize=10)  # fmt: skip
    fig.tight_layout()
    return _save(fig, out_dir, f"s4-traces-{safe_name(g.name)}.png")


def fig_mean_velocity(g: Group, main: dict, out_dir: Path) -> str:
    """The paper's Fig. 3: mean velocity per minute per strategy, convergence mean ± sd bars."""
    fig, axes = _figure(10.0, 5.0)
    ax = axes[0, 0]
    v = g.run.velocity
    end_s = (np.arange(g.n_periods) + 1) * g.period_s
    minute = np.ceil(end_s / 60.0 - 1e-9).astype(int)  # bin m holds ends in (60(m-1), 60m]
    bins = np.unique(minute)
    top = 0.0
    for strategy, rows in main.items():
        if not rows:
            continue
        per_bin = np.stack([v[rows][:, minute == m].mean(axis=1) for m in bins], axis=1)
        mean = per_bin.mean(axis=0)
        sem = per_bin.std(axis=0, ddof=1) / np.sqrt(len(rows)) if len(rows) > 1 else 0 * mean
        x = bins - 0.5
        ax.plot(
            x,
            mean,
            "o-",
            color=COLOURS.get(strategy),
            ms=3,
            lw=1.2,
            label=f"{strategy} ({len(rows)} trials)",
        )
        ax.fill_between(x, mean - sem, mean + sem, color=COLOURS.get(strategy), alpha=0.15)
        top = max(top, float(np.nanmax(mean + sem)))
    y = top * 1.08 if top > 0 else 0.01
    for strategy, rows in main.items():
        if strategy == "random" or not rows:
            continue
        conv = np.array(
            [g.trials[r]["convergence_time_s"] for r in rows if g.trials[r]["converged"]]
        )
        if conv.size:
            m, s = mean_sd(conv / 60)
            ax.errorbar(
                m,
                y,
                xerr=0 if not math.isfinite(s) else s,
                fmt="D",
                color=COLOURS.get(strategy),
                capsize=6,
                lw=2.5,
                ms=7,
            )
            ax.annotate(
                f"{strategy}: converged {conv.size}/{len(rows)}, {m:.1f} min",
                (m, y),
                xytext=(8, 5),
                textcoords="offset points",
                fontsize=8,
                color=COLOURS.get(strategy),
            )
        else:
            ax.annotate(
                f"{strategy}: none of {len(rows)} converged",
                (0.2, y),
                fontsize=8,
                color=COLOURS.get(strategy),
            )
        y += top * 0.09 if top > 0 else 0.001
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]), top=y + (top * 0.05 if top > 0 else 0.001))
    ax.set_xlim(0, bins[-1] if bins.size else 1)
    ax.set_xlabel("time (min)")
    ax.set_ylabel("mean velocity per minute (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(
        f"{g.robot} ({g.physics}): mean over trials, per minute (band ± 1 s.e.m.); "
        f"bars: convergence time mean ± sd\n{RULE}",
        fontsize=10,
    )
    fig.tight_layout()
    return _save(fig, out_dir, f"s5-mean-velocity-{safe_name(g.name)}.png")


def fig_bars(rows: list[dict], physics: str, window_text: str, out_dir: Path) -> str:
    """The paper's Fig. 4: window mean velocity ± 1 sd per robot and strategy."""
    robots = sorted({r["robot"] for r in rows}, key=robot_order)
    strategies = sorted({r["strategy"] for r in rows}, key=strategy_order)
    fig, axes = _figure(max(7.0, 1.4 * len(robots) + 3), 5.0)
    ax = axes[0, 0]
    w = 0.8 / max(1, len(strategies))
    for si, s in enumerate(strategies):
        xs, ms, sds = [], [], []
        for ri, rb in enumerate(robots):
            hit = [r for r in rows if r["robot"] == rb and r["strategy"] == s]
            if hit and hit[0]["n"]:
                xs.append(ri + (si - (len(strategies) - 1) / 2) * w)
                ms.append(hit[0]["mean"])
                sds.append(0.0 if not math.isfinite(hit[0]["sd"]) else hit[0]["sd"])
        ax.bar(xs, ms, w * 0.95, yerr=sds, capsize=3, color=COLOURS.get(s), label=s)
    ax.set_xticks(range(len(robots)), robots, rotation=20 if len(robots) > 4 else 0)
    ax.set_ylabel("mean velocity (m/s) ± 1 sd")
    ax.set_title(f"velocity per robot and strategy ({physics}), {window_text}", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return _save(fig, out_dir, f"s6-velocity-{safe_name(physics)}.png")


def fig_held(g: Group, controllers: list[str], out_dir: Path) -> str:
    """Velocity by position in the run of the executed controller, against the landscape's."""
    prof = an.held_profile(g.executed, g.run.reward, g.period_s, HELD_PERIODS * 2)
    fig, axes = _figure(8.0, 4.2)
    ax = axes[0, 0]
    colours = [f"C{i}" for i in range(10)]
    for i, letters in enumerate(controllers):
        code = an.letters_to_code(letters)
        (k,) = np.flatnonzero(prof["code"] == code)
        ok = prof["n_periods"][k] >= 5
        colour = colours[i % len(colours)]
        ax.plot(prof["position"][ok], prof["mean_velocity"][k][ok], "o-", color=colour,
                ms=3, label=f"{letters}")  # fmt: skip
        ax.axhline(float(g.land.velocity_of(code)), color=colour, ls="--", lw=1)
    ax.axvline(HELD_PERIODS, color="#999", lw=0.8)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel(f"periods held in a row (the last point: {HELD_PERIODS * 2} or more)")
    ax.set_ylabel("mean velocity (m/s)")
    ax.set_ylim(bottom=0)
    ax.set_title(f"{g.robot} ({g.physics}): held in the trials (points) against the landscape "
                 "(dashed)", fontsize=10)  # fmt: skip
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, out_dir, f"s2-held-{safe_name(g.name)}.png")
