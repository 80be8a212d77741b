"""`mjx-atron report`: one self-contained report of a sweep folder, beside the paper's numbers.

``write_report(sweep_dir, out_dir=None)`` writes into ``out_dir`` (default ``sweep_dir/report``,
which must not exist yet):

    report.html   self-contained: figures embedded as base64 data URIs, no external assets
    report.md     the same text, linking the PNG figures beside it
    *.png         the figures
    summary.json  landscapes, one entry per cell and per trial, Table 1, the paper comparison
    summary.csv   one row per cell

The ground truth of every (robot, physics) group is its controller landscape
(``mjx_atron.study.landscape``): every controller when 3^k <= landscape_limit, else a uniform sample
plus every controller a trial ended on. It is cached in ``sweep_dir/landscapes/`` as
``landscape-ROBOT-PHYSICS.csv/.json`` (computing it runs physics, minutes on a CPU) and reused
when present. Its optimal set (within the tolerance of the best) defines convergence, as in
``mjx_atron.analysis.stats``: the first period from which the censored preferred controller
(blips of 1-2 periods absorbed) stays in the set. Trials without an explicit initial Q skip the
initial phase (one period per action) before controllers are read. Paper figures come from
``paper_numbers.json`` beside this file, each with its source.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
import re
import sys
import time
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import stats

from mjx_atron.analysis import stats as an
from mjx_atron.core.defaults import PERIOD_S, REWARD, SETTLE_S
from mjx_atron.core.learner import INIT_PERIODS

PAPER_NUMBERS = Path(__file__).with_name("paper_numbers.json")  # (beside this file)
FORMAT = "mjx-atron-report/1"
MAX_BLIP = 2
TOLERANCE = 0.10
# the landscape against the trials: a controller held this many periods in a row (70 s), over at
# least this many such periods, is compared with its landscape velocity
HELD_PERIODS = 10
HELD_MIN_PERIODS = 20
HELD_MIN_TRIALS = 2
HELD_FIGURE_LINES = 6
STRATEGY_ORDER = ("random", "normal", "accelerated")
LEARNING = ("normal", "accelerated")
COLOURS = {"random": "#7f7f7f", "normal": "#1f77b4", "accelerated": "#d62728"}
PAPER_ROBOTS = ("two-wheeler", "snake-4", "bipedal", "tripedal", "quadrupedal", "crawler", "walker")
LEGGED = ("bipedal", "tripedal", "quadrupedal", "crawler", "walker")
PAIR_ORDER = ("LL", "SL", "RL", "RS", "SS", "LS", "LR", "SR", "RR")  # the paper's Fig. 2b axes
DPI = 100

SECTIONS = (
    "1. Setup",
    "2. Ground truth: controller landscapes",
    "3. Velocity map with learned paths",
    "4. Reward traces of typical trials",
    "5. Mean velocity over time and convergence",
    "6. Velocity per robot and strategy",
    "7. Controller transitions (Table 1)",
    "8. ALPHA x EPSILON",
    "9. Comparison with the paper",
    "10. Physics presets",
)

AGREES, DIFFERS, INCONCLUSIVE, NOT_COMPARABLE = (
    "agrees",
    "differs (significant)",
    "inconclusive",
    "not comparable",
)
DIFFERS_QUALITATIVE = "differs (qualitative)"  # a claim without a test (snake-4's gait)
STATUSES = (AGREES, DIFFERS, DIFFERS_QUALITATIVE, INCONCLUSIVE, NOT_COMPARABLE)
STATUS_CLASS = {
    AGREES: "agrees",
    DIFFERS: "differs",
    DIFFERS_QUALITATIVE: "differs",
    INCONCLUSIVE: "inconclusive",
    NOT_COMPARABLE: "nc",
}
STATUS_COLOR = {
    AGREES: "#c8ecd0",
    DIFFERS: "#f6c6c9",
    DIFFERS_QUALITATIVE: "#f6c6c9",
    INCONCLUSIVE: "#fbe7b0",
    NOT_COMPARABLE: "#e2e3e5",
}


def snake_gait_status(snake_best: float, others_best: list[float]) -> tuple[str, float, float]:
    """The paper's "the snake has no good gait", as a rule: its best controller is slower than
    every other robot's best and under half their median (a claim without a number: qualitative).
    Returns (status, the others' median best, their slowest best).
    """
    med = float(np.median(others_best))
    slowest = float(min(others_best))
    agrees = snake_best < slowest and snake_best < 0.5 * med
    return (AGREES if agrees else DIFFERS_QUALITATIVE), med, slowest


def glance_counts(counts: dict) -> list[tuple[str, int]]:
    """(status, count) for the at-a-glance line: every status, the rare qualitative one if seen."""
    return [(k, counts.get(k, 0)) for k in STATUSES if k != DIFFERS_QUALITATIVE or k in counts]


class ReportError(ValueError):
    """A folder that cannot be reported on, or a report folder that exists; one line."""


# -- small helpers --------------------------------------------------------------------------------


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(name))


def _log_default(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _packed_with(pack: dict | None, name: str) -> str:
    """The other groups a group shared its worlds with (sweep --pack), or "-" (alone)."""
    if not pack:
        return "-"
    return ", ".join(m for m in pack.get("members", []) if m != name) or "-"


def _f(x, digits: int = 4, thousands: bool = False) -> str:
    """A number for a table: '-' for missing."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:,.{digits}f}" if thousands else f"{x:.{digits}f}"


def _p(p) -> str:
    if p is None or not math.isfinite(p):
        return "-"
    return f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"


def _pct(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.0f}%"


def _mean_sd(x) -> tuple[float, float]:
    x = np.asarray(x, float)
    m = float(x.mean()) if x.size else float("nan")
    s = float(x.std(ddof=1)) if x.size > 1 else float("nan")
    return m, s


def _ci(x) -> tuple[float, float]:
    """Percentile bootstrap 95% CI of the mean; degenerate data give (x, x), n < 2 NaN."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return float("nan"), float("nan")
    if np.ptp(x) == 0:
        return float(x[0]), float(x[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return an.bootstrap_ci(x, n=5000)


def _wilson(k: int, n: int) -> tuple[float, float]:
    if n <= 0:
        return float("nan"), float("nan")
    ci = stats.binomtest(int(k), int(n)).proportion_ci(method="wilson")
    return float(ci.low), float(ci.high)


def _clean(obj):
    """JSON-ready: numpy scalars/arrays to Python, NaN/inf to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _robot_key(robot: str):
    base = next((b for b in PAPER_ROBOTS if robot == b or robot.startswith(b + "-")), None)
    if base is None:
        return (len(PAPER_ROBOTS), robot)
    return (PAPER_ROBOTS.index(base), robot)


def _strategy_key(s: str):
    return STRATEGY_ORDER.index(s) if s in STRATEGY_ORDER else len(STRATEGY_ORDER)


def load_paper_numbers(path: Path = PAPER_NUMBERS) -> dict:
    return json.loads(Path(path).read_text())["numbers"]


# -- the document: one list of blocks, rendered as Markdown and as HTML --------------------------


@dataclass
class Status:
    text: str

    @property
    def css(self) -> str:
        return STATUS_CLASS.get(self.text, "nc")


@dataclass
class Doc:
    blocks: list = field(default_factory=list)

    def h2(self, text):
        self.blocks.append(("h2", text))

    def h3(self, text):
        self.blocks.append(("h3", text))

    def p(self, text):
        self.blocks.append(("p", text))

    def note(self, text):
        self.blocks.append(("note", text))

    def table(self, header, rows):
        self.blocks.append(("table", list(header), [list(r) for r in rows]))

    def fig(self, filename, caption):
        self.blocks.append(("fig", filename, caption))


def _md_cell(v) -> str:
    text = v.text if isinstance(v, Status) else str(v)
    if isinstance(v, Status):
        text = f"**{text}**"
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(doc: Doc, title: str, intro: list[str]) -> str:
    out = [f"# {title}", ""]
    out += [*intro, ""]
    for b in doc.blocks:
        kind = b[0]
        if kind == "h2":
            out += [f"## {b[1]}", ""]
        elif kind == "h3":
            out += [f"### {b[1]}", ""]
        elif kind == "p":
            out += [b[1], ""]
        elif kind == "note":
            out += [f"> {b[1]}", ""]
        elif kind == "table":
            header, rows = b[1], b[2]
            out.append("| " + " | ".join(_md_cell(h) for h in header) + " |")
            out.append("|" + "|".join("---" for _ in header) + "|")
            out += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
            out.append("")
        elif kind == "fig":
            out += [f"![{b[2]}]({b[1]})", "", f"*{b[2]}*", ""]
    return "\n".join(out).rstrip() + "\n"


def _inline_html(text: str) -> str:
    """Escape, then `code` spans and **bold**."""
    t = html.escape(str(text))
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)


CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; color: #222;
       max-width: 1150px; margin: 2em auto; padding: 0 1.2em; line-height: 1.45; }
h1 { border-bottom: 2px solid #444; padding-bottom: .2em; }
h2 { border-bottom: 1px solid #bbb; padding-bottom: .15em; margin-top: 2.2em; }
h3 { margin-top: 1.5em; color: #333; }
table { border-collapse: collapse; margin: .8em 0 1.2em; font-size: 0.88em; }
th, td { border: 1px solid #ccc; padding: .25em .55em; text-align: left; vertical-align: top; }
th { background: #eef1f5; }
tr:nth-child(even) td { background: #fafafa; }
td.agrees { background: #c8ecd0 !important; font-weight: 600; }
td.differs { background: #f6c6c9 !important; font-weight: 600; }
td.inconclusive { background: #fbe7b0 !important; font-weight: 600; }
td.nc { background: #e2e3e5 !important; color: #555; }
figure { margin: 1em 0 1.6em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; margin-top: .3em; }
blockquote { margin: .8em 0; padding: .4em .9em; background: #fff8e1; border-left: 4px solid
             #e0a800; }
code { background: #f2f2f2; padding: 0 .25em; border-radius: 3px; }
nav ol { columns: 2; font-size: 0.95em; }
.glance span { display: inline-block; padding: .15em .6em; margin-right: .4em; border-radius: 4px; }
"""


def render_html(doc: Doc, title: str, intro: list[str], out_dir: Path, glance: dict) -> str:
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    parts += [f"<p>{_inline_html(t)}</p>" for t in intro]
    if glance:
        spans = "".join(
            f'<span class="{STATUS_CLASS[k]}" style="background:{STATUS_COLOR[k]}">'
            f"{html.escape(k)}: {n}</span>"
            for k, n in glance_counts(glance)
        )
        parts.append(f'<p class="glance">Paper comparison at a glance: {spans}</p>')
    toc = [b[1] for b in doc.blocks if b[0] == "h2"]
    parts.append(
        "<nav><ol>"
        + "".join(f'<li><a href="#s{i}">{html.escape(t)}</a></li>' for i, t in enumerate(toc))
        + "</ol></nav>"
    )
    n_h2 = 0
    for b in doc.blocks:
        kind = b[0]
        if kind == "h2":
            parts.append(f'<h2 id="s{n_h2}">{html.escape(b[1])}</h2>')
            n_h2 += 1
        elif kind == "h3":
            parts.append(f"<h3>{html.escape(b[1])}</h3>")
        elif kind == "p":
            parts.append(f"<p>{_inline_html(b[1])}</p>")
        elif kind == "note":
            parts.append(f"<blockquote>{_inline_html(b[1])}</blockquote>")
        elif kind == "table":
            header, rows = b[1], b[2]
            t = ["<table><thead><tr>"]
            t += [f"<th>{_inline_html(h)}</th>" for h in header]
            t.append("</tr></thead><tbody>")
            for r in rows:
                t.append("<tr>")
                for c in r:
                    if isinstance(c, Status):
                        t.append(f'<td class="{c.css}">{html.escape(c.text)}</td>')
                    else:
                        t.append(f"<td>{_inline_html(c)}</td>")
                t.append("</tr>")
            t.append("</tbody></table>")
            parts.append("".join(t))
        elif kind == "fig":
            data = base64.b64encode((out_dir / b[1]).read_bytes()).decode("ascii")
            parts.append(
                f'<figure><img alt="{html.escape(b[2])}" src="data:image/png;base64,{data}">'
                f"<figcaption>{_inline_html(b[2])}</figcaption></figure>"
            )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


# -- ground truth ---------------------------------------------------------------------------------


@dataclass
class GroundTruth:
    """A controller landscape, read from the cache or just computed (no jax needed to read)."""

    robot: str
    physics: str
    controllers: list[str]
    mean_velocity: np.ndarray
    std_velocity: np.ndarray
    optimal: np.ndarray
    enumerated: bool
    space: int
    tolerance: float
    periods: int
    repeats: int
    wall_s: float  # every call's that computed it (resumes from a checkpoint included)
    origin: str = "cached"  # or "computed"
    calls: int = 1
    files: tuple = ()

    def order(self) -> np.ndarray:
        return np.argsort(-self.mean_velocity, kind="stable")

    @property
    def codes(self) -> np.ndarray:
        return np.array([an.letters_to_code(c) for c in self.controllers], np.int64)

    @property
    def optimal_codes(self) -> np.ndarray:
        return self.codes[self.optimal]

    @property
    def optimal_letters(self) -> list[str]:
        return [self.controllers[i] for i in self.order() if self.optimal[i]]

    @property
    def best(self) -> tuple[str, float]:
        i = int(self.order()[0])
        return self.controllers[i], float(self.mean_velocity[i])

    def velocity_of(self, codes) -> np.ndarray:
        """Landscape mean velocity of each code (NaN where the controller was not evaluated)."""
        lookup = dict(zip(self.codes.tolist(), self.mean_velocity.tolist(), strict=True))
        codes = np.asarray(codes, np.int64)
        return np.vectorize(lambda c: lookup.get(int(c), np.nan), otypes=[float])(codes)

    @property
    def method(self) -> str:
        return "enumerated" if self.enumerated else "sampled uniformly, plus extras"


def landscape_paths(sweep_dir: Path, robot: str, physics: str) -> tuple[Path, Path]:
    stem = f"landscape-{_safe(robot)}-{_safe(physics)}"
    folder = Path(sweep_dir) / "landscapes"
    return folder / f"{stem}.csv", folder / f"{stem}.json"


def landscape_checkpoint(sweep_dir: Path, robot: str, physics: str) -> Path:
    """Where a landscape being computed into sweep_dir/landscapes keeps its progress."""
    return landscape_paths(sweep_dir, robot, physics)[0].with_suffix(".partial.npz")


def write_landscape_cache(land: GroundTruth, csv_path: Path, json_path: Path, extra: dict):
    from mjx_atron.study.landscape import write_landscape_csv

    csv_path.parent.mkdir(parents=True, exist_ok=True)
    write_landscape_csv(land, csv_path)
    meta = {
        "robot": land.robot,
        "physics": land.physics,
        "controllers_evaluated": len(land.controllers),
        "controller_space": land.space,
        "method": land.method,
        "periods": land.periods,
        "repeats": land.repeats,
        "tolerance": land.tolerance,
        "best": land.best[0],
        "best_velocity": land.best[1],
        "optimal": land.optimal_letters,
        "wall_s": land.wall_s,
        "calls": land.calls,
        **extra,
    }
    json_path.write_text(json.dumps(_clean(meta), indent=2) + "\n")


def read_landscape_cache(
    csv_path: Path, json_path: Path, n_active: int
) -> tuple[GroundTruth, dict]:
    """A cached landscape and the JSON it was read from (its morphology, its sample); ValueError
    if the files are not a landscape of n_active modules.
    """
    meta = json.loads(json_path.read_text())
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{csv_path} holds no controllers")
    controllers = [r["controller"].strip() for r in rows]
    if any(len(c) != n_active or set(c) - set(an.LETTERS) for c in controllers):
        raise ValueError(f"{csv_path}: controllers are not {n_active} letters of S, R, L")
    method = str(meta.get("method", "enumerated"))
    land = GroundTruth(
        robot=str(meta.get("robot", "")),
        physics=str(meta.get("physics", "")),
        controllers=controllers,
        mean_velocity=np.array([float(r["mean_velocity"]) for r in rows]),
        std_velocity=np.array([float(r["std_velocity"]) for r in rows]),
        optimal=np.array([r["optimal"].strip() in ("1", "True", "true") for r in rows]),
        enumerated=method.startswith("enumerated"),
        space=int(meta.get("controller_space", 3**n_active)),
        tolerance=float(meta.get("tolerance", TOLERANCE)),
        periods=int(meta.get("periods", 0)),
        repeats=int(meta.get("repeats", 0)),
        wall_s=float(meta.get("wall_s", 0.0)),
        origin="cached",
        calls=int(meta.get("calls", 1)),
        files=(csv_path, json_path),
    )
    return land, meta


def _trial_config(config: dict):
    """The TrialConfig of a landscape: the sweep's period, settle time and reward, and the
    engine the report was asked to compute landscapes with (not the run's: `landscape_engine`).
    """
    from mjx_atron.core.trial import TrialConfig

    return TrialConfig(
        period_s=float(config.get("period_s", PERIOD_S)),
        settle_s=float(config.get("settle_s", SETTLE_S)),
        reward=str(config.get("reward", REWARD)),
        engine=str(config.get("landscape_engine", "jax")),
    )


def _compute_landscape(morph, physics, config: dict, limit, extra, periods, repeats,
                       checkpoint=None, log=None):  # fmt: skip
    """Run mjx_atron.study.landscape for one robot (imports jax; minutes on a CPU), continuing from
    and saving to `checkpoint` (landscape.CheckpointError when it belongs to other settings).
    """
    from mjx_atron.study import landscape as ls

    trial_config = _trial_config(config)
    land = ls.compute_landscape(
        morph,
        physics,
        periods=periods,
        repeats=repeats,
        limit=limit,
        extra=extra,
        tolerance=TOLERANCE,
        config=trial_config,
        checkpoint=checkpoint,
        log=log,
    )
    mean, std, opt = land.mean_velocity, land.std_velocity, land.optimal
    controllers, enumerated, wall = land.controllers, land.enumerated, land.wall_s
    return GroundTruth(
        robot=morph.name,
        physics=physics,
        controllers=list(controllers),
        mean_velocity=np.asarray(mean, float),
        std_velocity=np.asarray(std, float),
        optimal=np.asarray(opt, bool),
        enumerated=bool(enumerated),
        space=3 ** int(morph.active.sum()),
        tolerance=TOLERANCE,
        periods=periods,
        repeats=repeats,
        wall_s=float(wall),
        origin="computed",
        calls=land.calls,
    )


# -- per-group analysis ---------------------------------------------------------------------------


@dataclass
class Group:
    """One (robot, physics) run of the sweep with its landscape and per-trial results."""

    name: str
    run: object
    robot: str
    physics: str
    morph: object
    n_periods: int
    period_s: float
    window: tuple[float, float]
    land: GroundTruth | None = None
    land_note: str = ""
    codes: np.ndarray | None = None  # (trials, periods) preferred controller codes
    trials: list = field(default_factory=list)  # per-trial dicts
    executed: np.ndarray | None = None  # (trials, periods) executed controller codes
    check: dict | None = None  # landscape_check, once the trials are analysed

    @property
    def active_idx(self) -> np.ndarray:
        return np.flatnonzero(self.morph.active)

    @property
    def active_names(self) -> list[str]:
        return self.morph.active_names

    @property
    def k(self) -> int:
        """The number of active modules."""
        return int(self.morph.active.sum())

    def rows(self, strategy=None, cells=None) -> list[int]:
        return [
            i
            for i, t in enumerate(self.trials)
            if (strategy is None or t["strategy"] == strategy)
            and (cells is None or t["cell"] in cells)
        ]


def _window(minutes: float, n_periods: int, period_s: float, paper_window) -> tuple:
    end = n_periods * period_s / 60.0
    lo, hi = paper_window
    if minutes >= hi and end >= hi - period_s / 60.0:
        return float(lo), float(hi)
    return max(0.0, end - (hi - lo)), end


def _analyse_trials(g: Group) -> None:
    run = g.run
    g.codes = an.controller_codes(run.q, g.active_idx) if g.n_periods else None
    if g.n_periods:
        g.executed = an.executed_codes(run.action, g.active_idx)
    opt = g.land.optimal_codes if g.land is not None else None
    lo, hi = g.window
    try:
        velocity = an.window_mean_velocity(run.reward, g.period_s, lo, hi)
    except ValueError:
        velocity = np.full(len(run.trials), np.nan)
    g.trials = []
    for i, t in enumerate(run.trials):
        start = 0 if t.get("q_init") else INIT_PERIODS
        row = g.codes[i, start:] if g.codes is not None else np.zeros(0, np.int64)
        rec = {
            "group": g.name,
            "robot": g.robot,
            "physics": g.physics,
            "cell": int(t.get("cell", 0)),
            "strategy": t["strategy"],
            "alpha": float(t["alpha"]),
            "epsilon": float(t["epsilon"]),
            "q_init": t.get("q_init"),
            "index": int(t["index"]),
            "seed": int(t["seed"]),
            "start_period": start,
            "velocity": float(velocity[i]),
            "final_controller": None,
            "final_in_optimal": None,
            "final_landscape_velocity": float("nan"),
            "final_share_of_best": float("nan"),
            "converged": False,
            "convergence_period": -1,
            "convergence_time_s": float("nan"),
            "transitions": [],
            "n_transitions": 0,
            "n_transitions_to_convergence": -1,
        }
        if row.size:
            censored = an.censor_blips(row, MAX_BLIP)
            tr = [(p + start, a, b, s) for p, a, b, s in an.transitions(row, g.k, MAX_BLIP)]
            final = int(censored[-1])
            rec["final_controller"] = an.code_to_letters(final, g.k)
            rec["transitions"] = tr
            rec["n_transitions"] = len(tr)
            rec["initial_controller"] = an.code_to_letters(int(censored[0]), g.k)
            if opt is not None:
                conv = an.convergence_period(row, opt, MAX_BLIP)
                rec["final_in_optimal"] = bool(np.isin(final, opt))
                rec["final_landscape_velocity"] = float(g.land.velocity_of(final))
                rec["final_share_of_best"] = (
                    rec["final_landscape_velocity"] / g.land.best[1]
                    if g.land.best[1] > 0
                    else float("nan")
                )
                if conv >= 0:
                    rec["converged"] = True
                    rec["convergence_period"] = int(conv + start)
                    rec["convergence_time_s"] = an.convergence_time_s(conv + start, g.period_s)
                    rec["n_transitions_to_convergence"] = sum(1 for x in tr if x[0] <= conv + start)
        g.trials.append(rec)
    g.check = landscape_check(g)


def _main_cells(cells: list[dict], strategy: str) -> list[int]:
    """The cell(s) of one strategy that figures use: the paper's ALPHA 0.1 / EPSILON 0.2 if any."""
    mine = [c for c in cells if c["strategy"] == strategy]
    if not mine:
        return []
    paper = [
        c
        for c in mine
        if abs(c["alpha"] - 0.1) < 1e-9 and (strategy == "random" or abs(c["epsilon"] - 0.2) < 1e-9)
    ]
    return [(paper or mine)[0]["cell"]]


def _typical(g: Group, rows: list[int], count: int) -> list[int]:
    """Trials around the median convergence time (then the median velocity if too few converged)."""
    conv = sorted(
        (r for r in rows if g.trials[r]["converged"]),
        key=lambda r: (g.trials[r]["convergence_time_s"], r),
    )
    picks = []
    if conv:
        m = (len(conv) - 1) // 2
        order = [m]
        for d in range(1, len(conv)):
            order += [m + d, m - d]
        picks = [conv[i] for i in order if 0 <= i < len(conv)][:count]
    if len(picks) < count:
        rest = [r for r in rows if r not in picks]
        if rest:
            v = np.array([g.trials[r]["velocity"] for r in rest])
            med = np.nanmedian(v) if np.isfinite(v).any() else 0.0
            rest.sort(key=lambda r: (abs(np.nan_to_num(g.trials[r]["velocity"] - med, nan=1e9)), r))
            picks += rest[: count - len(picks)]
    return picks


def _transition_table(g: Group, rows: list[int]) -> dict | None:
    if g.land is None or not rows or g.codes is None:
        return None
    starts = {g.trials[r]["start_period"] for r in rows}
    if len(starts) != 1:
        return None
    start = starts.pop()
    if g.codes.shape[1] <= start:
        return None
    res = an.transitions_before_convergence(
        g.codes[rows], g.k, g.land.optimal_codes, MAX_BLIP, converged_only=True, start=start
    )
    res["per_trial"] = res["per_trial"].tolist()
    return res


def _cell_summary(g: Group | None, cell: dict) -> dict:
    base = {
        "cell": cell["cell"],
        "group": cell["group"],
        "robot": cell["robot"],
        "physics": cell["physics"],
        "strategy": cell["strategy"],
        "alpha": cell["alpha"],
        "epsilon": cell["epsilon"],
        "q_init": cell["q_init"],
        "n_trials": 0,
    }
    if g is None:
        return base | {"note": "group not run"}
    rows = g.rows(cells={cell["cell"]})
    v = np.array([g.trials[r]["velocity"] for r in rows], float)
    conv = np.array([g.trials[r]["convergence_time_s"] for r in rows if g.trials[r]["converged"]])
    tr = _transition_table(g, rows)
    vm, vs = _mean_sd(v)
    cm, cs = _mean_sd(conv)
    known = g.land is not None
    return base | {
        "n_trials": len(rows),
        "velocity_mean": vm,
        "velocity_sd": vs,
        "velocity_ci_lo": _ci(v)[0],
        "velocity_ci_hi": _ci(v)[1],
        "n_converged": int(conv.size) if known else None,
        "converged_fraction": conv.size / len(rows) if rows and known else float("nan"),
        "convergence_s_mean": cm,
        "convergence_s_sd": cs,
        "convergence_s_ci_lo": _ci(conv)[0],
        "convergence_s_ci_hi": _ci(conv)[1],
        "transitions_mean": tr["mean"] if tr else float("nan"),
        "transitions_sd": tr["sd"] if tr else float("nan"),
        "final_optimal_fraction": (
            float(np.mean([bool(g.trials[r]["final_in_optimal"]) for r in rows]))
            if rows and known
            else float("nan")
        ),
        "final_share_median": (
            float(np.median([g.trials[r]["final_share_of_best"] for r in rows]))
            if rows and known
            else float("nan")
        ),
        "window_min": list(g.window),
    }


CSV_FIELDS = [
    "cell",
    "group",
    "robot",
    "physics",
    "strategy",
    "alpha",
    "epsilon",
    "q_init",
    "n_trials",
    "velocity_mean",
    "velocity_sd",
    "velocity_ci_lo",
    "velocity_ci_hi",
    "n_converged",
    "converged_fraction",
    "convergence_s_mean",
    "convergence_s_sd",
    "convergence_s_ci_lo",
    "convergence_s_ci_hi",
    "transitions_mean",
    "transitions_sd",
    "final_optimal_fraction",
    "final_share_median",
]


# -- figures --------------------------------------------------------------------------------------


def _figure(w: float, h: float, nrows: int = 1, ncols: int = 1, **kw):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=DPI)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _save(fig, out_dir: Path, name: str) -> str:
    fig.savefig(out_dir / name, dpi=DPI)
    return name


def _map_rc(letters: str) -> tuple[int, int]:
    return PAIR_ORDER.index(letters[0] + letters[2]), PAIR_ORDER.index(letters[1] + letters[3])


def _path_of(g: Group, r: int) -> list[str]:
    t = g.trials[r]
    if t["final_controller"] is None:
        return []
    states = [t["initial_controller"]] + [
        an.code_to_letters(b, g.k) for _, _, b, _ in t["transitions"]
    ]
    return states


def fig_velocity_map(g: Group, paths: dict, out_dir: Path) -> str:
    """The paper's Fig. 2b: a 9x9 map of the 4-active controllers with learned paths."""
    from matplotlib import patheffects as pe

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
        f"stars: optimal set; circle: first controller after start, square: last"
    )
    fig.tight_layout()
    return _save(fig, out_dir, f"s3-map-{_safe(g.name)}.png")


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
    from matplotlib.patches import Patch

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
    return _save(fig, out_dir, f"s3-ranked-{_safe(g.name)}.png")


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
        if start:
            ax.axvspan(0, t_min[start - 1], color="#dddddd", alpha=0.6, label="initial phase")
        if t["converged"]:
            ax.axvline(
                t["convergence_time_s"] / 60,
                color="#2ca02c",
                ls="--",
                lw=1.2,
                label=f"converged ({t['convergence_time_s'] / 60:.1f} min)",
            )
        conv = (
            "not converged"
            if not t["converged"]
            else f"converged at {t['convergence_time_s']:.0f} s"
        )
        ax.set_title(
            f"{strategy}, trial {t['index']} (cell {t['cell']}): {conv}, final controller "
            f"{t['final_controller']}",
            fontsize=10,
        )
        ax.set_ylabel("velocity (m/s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    axes[-1, 0].set_xlabel("time (min)")
    fig.suptitle(f"{g.robot} ({g.physics}): reward traces of the median-convergence trials")
    fig.tight_layout()
    return _save(fig, out_dir, f"s4-traces-{_safe(g.name)}.png")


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
            m, s = _mean_sd(conv / 60)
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
        f"bars: convergence time mean ± sd",
        fontsize=10,
    )
    fig.tight_layout()
    return _save(fig, out_dir, f"s5-mean-velocity-{_safe(g.name)}.png")


def fig_bars(rows: list[dict], physics: str, window_text: str, out_dir: Path) -> str:
    """The paper's Fig. 4: window mean velocity ± 1 sd per robot and strategy."""
    robots = sorted({r["robot"] for r in rows}, key=_robot_key)
    strategies = sorted({r["strategy"] for r in rows}, key=_strategy_key)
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
    return _save(fig, out_dir, f"s6-velocity-{_safe(physics)}.png")


def fig_heatmaps(g: Group, strategy: str, cells: list[dict], out_dir: Path) -> str:
    alphas = sorted({c["alpha"] for c in cells})
    epsilons = sorted({c["epsilon"] for c in cells})
    vel = np.full((len(alphas), len(epsilons)), np.nan)
    conv = np.full_like(vel, np.nan)
    frac = np.full_like(vel, np.nan)
    for c in cells:
        i, j = alphas.index(c["alpha"]), epsilons.index(c["epsilon"])
        vel[i, j] = c["velocity_mean"]
        conv[i, j] = c["convergence_s_mean"] / 60 if c["convergence_s_mean"] is not None else np.nan
        frac[i, j] = c["converged_fraction"]
    fig, axes = _figure(11.0, 0.5 * len(alphas) + 3.4, ncols=2)
    for ax, data, label, cmap in (
        (axes[0, 0], vel, "final velocity (m/s)", "viridis"),
        (axes[0, 1], conv, "mean convergence time (min)", "magma_r"),
    ):
        im = ax.imshow(data, cmap=cmap, origin="lower", aspect="auto")
        fig.colorbar(im, ax=ax, label=label)
        ax.set_xticks(range(len(epsilons)), [f"{e:g}" for e in epsilons])
        ax.set_yticks(range(len(alphas)), [f"{a:g}" for a in alphas])
        ax.set_xlabel("EPSILON")
        ax.set_ylabel("ALPHA")
        for i in range(len(alphas)):
            for j in range(len(epsilons)):
                txt = "-" if not np.isfinite(data[i, j]) else f"{data[i, j]:.3g}"
                if data is conv:
                    txt += f"\n{_pct(frac[i, j])} conv."
                ax.text(
                    j,
                    i,
                    txt,
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white",
                    path_effects=_outline(),
                )
        ax.set_title(label, fontsize=10)
    fig.suptitle(f"{g.robot} ({g.physics}), {strategy}: ALPHA x EPSILON")
    fig.tight_layout()
    return _save(fig, out_dir, f"s8-alpha-epsilon-{_safe(g.name)}-{strategy}.png")


def _outline():
    from matplotlib import patheffects as pe

    return [pe.withStroke(linewidth=2.5, foreground="black")]


# -- the paper comparison -------------------------------------------------------------------------


def _row(result, physics, paper, ours, diff, test, status, note=""):
    return {
        "result": result,
        "physics": physics,
        "paper": paper,
        "ours": ours,
        "difference": diff,
        "test": test,
        "status": status,
        "note": note,
    }


def _greater(a, b) -> tuple[float, str]:
    """One-sided Welch P that a's mean exceeds b's, and the claim's status: agrees when it does
    significantly, differs when b's exceeds a's significantly, else inconclusive.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = float(stats.ttest_ind(a, b, equal_var=False, alternative="greater").pvalue)
        p_rev = float(stats.ttest_ind(a, b, equal_var=False, alternative="less").pvalue)
    return p, AGREES if p < 0.05 else DIFFERS if p_rev < 0.05 else INCONCLUSIVE


def _status_one_sample(x, value) -> tuple[str, str, float]:
    """(status, test text, P) of a one-sample t test of x's mean against value."""
    x = np.asarray(x, float)
    if x.size < 2:
        return NOT_COMPARABLE, "fewer than 2 values", float("nan")
    if np.ptp(x) == 0:
        p = 1.0 if x[0] == value else 0.0
    else:
        p = float(stats.ttest_1samp(x, value).pvalue)
    lo, hi = _ci(x)
    return (
        AGREES if p >= 0.05 else DIFFERS,
        f"one-sample t vs {value:g}: P = {_p(p)}; 95% CI {lo:.4g}-{hi:.4g}",
        p,
    )


class Comparison:
    """Builds the rows of the paper comparison from the analysed groups."""

    def __init__(self, groups: list[Group], cells: list[dict], minutes: float, paper: dict):
        self.groups = groups
        self.cells = cells
        self.minutes = minutes
        self.paper = paper
        self.rows: list[dict] = []
        self.too_short = minutes < paper["trial_minutes"]["value"]
        self.short_note = (
            f"the sweep's trials last {minutes:g} min; the paper's "
            f"{paper['trial_minutes']['value']} min (our numbers shown for information)"
        )
        # the (robot, physics) groups the sweep plans, and those it has not started yet
        self.planned = {(c["robot"], c["physics"]) for c in cells}
        self.not_run = self.planned - {(g.robot, g.physics) for g in groups}
        running = [g for g in groups if g.run.meta.get("status") != "complete"]
        if running:  # an unfinished sweep: its trials so far are shorter than the paper's
            so_far = min(g.n_periods * g.period_s / 60.0 for g in running)
            self.too_short = True
            self.short_note = (
                f"the sweep is unfinished: {len(running)} group(s) have run {so_far:.3g} of "
                f"{minutes:g} min so far (our numbers shown for information)"
            )

    def not_run_yet(self, physics: str, robots) -> bool:
        return any((r, physics) in self.not_run for r in robots)

    def lacks(self, physics: str, robots: list[str], what: str) -> str:
        """Why a row has no numbers: the sweep lacks `what`, or it has not run it yet."""
        if self.not_run_yet(physics, robots):
            verb = "has" if len(robots) == 1 else "have"
            return f"{what} {verb} not run yet (the sweep is unfinished)"
        return f"the sweep lacks {what}"

    def lacks_quad4(self, physics: str) -> str:
        return self.lacks(physics, ["quadrupedal-4active"], "the 4-active quadrupedal")

    def quad4_group(self, physics: str) -> Group | None:
        """The 4-active quadrupedal's group under `physics`: the paper's Sec. 3.2 and Table 1."""
        return self.group(physics, lambda g: g.robot.startswith("quadrupedal") and g.k == 4)

    def presets(self) -> list[str]:
        return sorted({g.physics for g in self.groups}) or ["-"]

    def main_rows(self, g: Group, strategy: str) -> list[int]:
        cells = [c for c in self.cells if c["group"] == g.name]
        return g.rows(strategy, set(_main_cells(cells, strategy)))

    def group(self, physics, pred) -> Group | None:
        hits = [g for g in self.groups if g.physics == physics and pred(g)]
        return hits[0] if hits else None

    def conv(self, g: Group, rows) -> np.ndarray:
        return np.array(
            [g.trials[r]["convergence_time_s"] for r in rows if g.trials[r]["converged"]]
        )

    def limit(self, status: str) -> str:
        return NOT_COMPARABLE if self.too_short else status

    def build(self) -> list[dict]:
        for physics in self.presets():
            self.quad4(physics)
            self.quad4_velocity(physics)
            self.table1(physics)
            self.seven(physics)
        return self.rows

    # 4-active quadrupedal: convergence times (paper Sec. 3.2)
    def quad4(self, physics):
        pn = self.paper
        g = self.quad4_group(physics)
        names = {
            "accelerated": "quad4_convergence_accelerated_s",
            "normal": "quad4_convergence_normal_s",
        }
        conv = {}
        for strategy, key in names.items():
            value = pn[key]["value"]
            label = f"4-active quadrupedal, {strategy}: time to converge (s)"
            if g is None or not self.main_rows(g, strategy) or g.land is None:
                why = (
                    self.lacks_quad4(physics)
                    if g is None
                    else (f"no {strategy} trials" if g.land is not None else "no landscape")
                )
                self.rows.append(
                    _row(label, physics, f"{value}", "-", "-", "-", NOT_COMPARABLE, why)
                )
                continue
            rows = self.main_rows(g, strategy)
            c = self.conv(g, rows)
            conv[strategy] = c
            m, s = _mean_sd(c)
            status, test, _ = _status_one_sample(c, value)
            note = self.short_note if self.too_short else ""
            q = {tuple(g.trials[r]["q_init"] or ()) for r in rows}
            if q != {(0.1, 0.0, 0.0)}:
                note = (
                    note + "; " if note else ""
                ) + "initial Q is not [0.1, 0, 0] as in the paper"
            self.rows.append(
                _row(
                    label,
                    physics,
                    f"{value} (n {pn[key]['n']})",
                    f"{_f(m, 0)} (sd {_f(s, 0)}), {c.size}/{len(rows)} converged",
                    f"{m - value:+.0f} s" if c.size else "-",
                    test,
                    self.limit(status),
                    note,
                )
            )
        p_paper = pn["quad4_convergence_welch_p"]["value"]
        label = "4-active quadrupedal: accelerated converges faster than normal (Welch P)"
        a, b = conv.get("accelerated"), conv.get("normal")
        if a is None or b is None or a.size < 2 or b.size < 2:
            why = (
                self.lacks_quad4(physics)
                if g is None
                else "needs 2+ converged trials of both strategies"
            )
            self.rows.append(
                _row(label, physics, f"P = {p_paper}", "-", "-", "-", NOT_COMPARABLE, why)
            )
            return
        _, _, p = an.welch(a, b)
        faster = a.mean() < b.mean()
        status = AGREES if (p < 0.05 and faster) else DIFFERS if p < 0.05 else INCONCLUSIVE
        self.rows.append(
            _row(
                label,
                physics,
                f"P = {p_paper} (accelerated faster)",
                f"P = {_p(p)} (accelerated {'faster' if faster else 'slower'}: "
                f"{a.mean():.0f} vs {b.mean():.0f} s)",
                f"{a.mean() - b.mean():.0f} s",
                "Welch t, two-sided",
                self.limit(status),
                self.short_note if self.too_short else "",
            )
        )

    def quad4_velocity(self, physics):
        """The paper's 'accelerated learning on average reaches a higher velocity' (Sec. 3.2)."""
        label = "4-active quadrupedal: accelerated reaches a higher velocity than normal"
        g = self.quad4_group(physics)
        v = {}
        if g is not None:
            for s in LEARNING:
                v[s] = np.array([g.trials[r]["velocity"] for r in self.main_rows(g, s)])
        if g is None or min(x.size for x in v.values()) < 2:
            why = self.lacks_quad4(physics) if g is None else "needs 2+ trials of both strategies"
            self.rows.append(_row(label, physics, "yes", "-", "-", "-", NOT_COMPARABLE, why))
            return
        a, b = v["accelerated"], v["normal"]
        p, status = _greater(a, b)
        w0, w1 = g.window
        self.rows.append(
            _row(
                label,
                physics,
                "yes",
                f"accelerated {a.mean():.4f} vs normal {b.mean():.4f} m/s over minutes "
                f"{w0:.3g}-{w1:.3g}, P = {_p(p)}",
                f"{a.mean() - b.mean():+.4f} m/s",
                "Welch t, one-sided (accelerated > normal)",
                self.limit(status),
                self.short_note if self.too_short else "",
            )
        )

    def table1(self, physics):
        pn = self.paper
        g = self.quad4_group(physics)
        for strategy in LEARNING:
            ref = pn[f"table1_transitions_{strategy}"]
            shares = pn[f"table1_share_{strategy}"]
            label = f"Table 1, {strategy}: transitions per trial"
            tr = _transition_table(g, self.main_rows(g, strategy)) if g is not None else None
            if tr is None or tr["n_counted"] == 0:
                why = self.lacks_quad4(physics) if g is None else "no converged trials"
                paper_text = f"{ref['mean']} ({ref['sd']}); " + ", ".join(
                    f"{k}-step {_pct(shares[str(k)])}" for k in (1, 2, 3, 4)
                )
                self.rows.append(
                    _row(
                        f"Table 1, {strategy}: transitions per trial and 1-4-step shares",
                        physics,
                        paper_text,
                        "-",
                        "-",
                        "-",
                        NOT_COMPARABLE,
                        why,
                    )
                )
                continue
            x = np.asarray(tr["per_trial"], float)
            m, s = _mean_sd(x)
            if x.size >= 2 and math.isfinite(s) and s > 0:
                p = float(
                    stats.ttest_ind_from_stats(
                        m, s, x.size, ref["mean"], ref["sd"], ref["n"], equal_var=False
                    ).pvalue
                )
                status = AGREES if p >= 0.05 else DIFFERS
                test = f"Welch t from the paper's mean/sd (n {ref['n']}): P = {_p(p)}"
            else:
                status, test, _ = _status_one_sample(x, ref["mean"])
            note = self.short_note if self.too_short else ""
            self.rows.append(
                _row(
                    label,
                    physics,
                    f"{ref['mean']} ({ref['sd']})",
                    f"{_f(m, 2)} ({_f(s, 2)}), {x.size} trials",
                    _f(m - ref["mean"], 2),
                    test,
                    self.limit(status),
                    note,
                )
            )
            n = tr["n_transitions"]
            for k in (1, 2, 3, 4):
                cnt = tr["size_counts"].get(k, 0)
                share = cnt / n if n else float("nan")
                pv = shares[str(k)]
                if n == 0:
                    self.rows.append(
                        _row(
                            f"Table 1, {strategy}: {k}-step share",
                            physics,
                            _pct(pv),
                            "-",
                            "-",
                            "-",
                            NOT_COMPARABLE,
                            "no transitions",
                        )
                    )
                    continue
                p = float(stats.binomtest(cnt, n, pv).pvalue)
                lo, hi = _wilson(cnt, n)
                if pv == 0.0 and cnt:  # the paper's share is none: one such transition refutes it
                    test = f"paper saw none; {cnt} seen here"
                else:
                    test = f"binomial test vs {pv:g}: P = {_p(p)}"
                self.rows.append(
                    _row(
                        f"Table 1, {strategy}: {k}-step share",
                        physics,
                        _pct(pv),
                        f"{_pct(share)} ({cnt}/{n}; Wilson 95% {_pct(lo)}-{_pct(hi)})",
                        f"{100 * (share - pv):+.0f} points",
                        test,
                        self.limit(AGREES if p >= 0.05 else DIFFERS),
                        note,
                    )
                )

    def seven(self, physics):
        pn = self.paper
        note = self.short_note if self.too_short else ""
        by_robot = {g.robot: g for g in self.groups if g.physics == physics}
        absent = [r for r in pn["seven_robots"]["value"] if r not in by_robot]
        if absent:
            self.rows.append(
                _row(
                    f"{', '.join(absent)}: learning beats random",
                    physics,
                    "yes",
                    "-",
                    "-",
                    "-",
                    NOT_COMPARABLE,
                    self.lacks(
                        physics, absent, "this robot" if len(absent) == 1 else "these robots"
                    ),
                )
            )
        for robot in pn["seven_robots"]["value"]:
            label = f"{robot}: learning beats random (window velocity, one-sided Welch)"
            g = by_robot.get(robot)
            if g is None:
                continue
            rnd = self.main_rows(g, "random")
            if not rnd:
                self.rows.append(
                    _row(label, physics, "yes", "-", "-", "-", NOT_COMPARABLE, "no random trials")
                )
                continue
            vr = np.array([g.trials[r]["velocity"] for r in rnd])
            parts, statuses, diffs = [], [], []
            for s in LEARNING:
                rows = self.main_rows(g, s)
                if not rows:
                    continue
                vl = np.array([g.trials[r]["velocity"] for r in rows])
                if vl.size < 2 or vr.size < 2:
                    statuses.append(NOT_COMPARABLE)
                    parts.append(f"{s} {vl.mean():.4f} vs random {vr.mean():.4f} m/s (n < 2)")
                    continue
                p, status = _greater(vl, vr)
                statuses.append(status)
                parts.append(f"{s} {vl.mean():.4f} vs random {vr.mean():.4f} m/s, P = {_p(p)}")
                diffs.append(f"{s} {vl.mean() - vr.mean():+.4f}")
            if not statuses:
                self.rows.append(
                    _row(label, physics, "yes", "-", "-", "-", NOT_COMPARABLE, "no learning trials")
                )
                continue
            status = (
                DIFFERS
                if DIFFERS in statuses
                else NOT_COMPARABLE
                if NOT_COMPARABLE in statuses
                else INCONCLUSIVE
                if INCONCLUSIVE in statuses
                else AGREES
            )
            self.rows.append(
                _row(
                    label,
                    physics,
                    "yes (both strategies, Fig. 4)",
                    "; ".join(parts),
                    "; ".join(diffs) + " m/s",
                    "Welch t, one-sided (learned > random)",
                    self.limit(status),
                    note,
                )
            )

        # 115 of 120 non-snake trials converged; mean convergence under 15 min
        others = [r for r in pn["seven_robots"]["value"] if r != "snake-4"]
        present = [r for r in others if r in by_robot and by_robot[r].land is not None]
        k = n = 0
        conv_all = []
        for r in present:
            g = by_robot[r]
            for s in LEARNING:
                rows = self.main_rows(g, s)
                n += len(rows)
                c = self.conv(g, rows)
                k += c.size
                conv_all += c.tolist()
        ref = pn["nonsnake_converged"]
        label = "six non-snake robots: trials converged within 60 min"
        partial = len(present) < len(others)
        why = ""
        # only the rows that count convergence to the landscapes' optimal sets carry the doubt
        doubt = _ground_truth_doubt([by_robot[r] for r in present])
        conv_note = "; ".join(x for x in (note, doubt) if x)
        if partial:
            why = f"the sweep has {len(present)} of the {len(others)} non-snake robots"
            if self.not_run_yet(physics, [r for r in others if r not in present]):
                why = (f"{len(present)} of the {len(others)} non-snake robots have run (the sweep "
                       "is unfinished)")  # fmt: skip
        if n == 0:
            self.rows.append(
                _row(
                    label,
                    physics,
                    f"{ref['value']}/{ref['of']} (96%)",
                    "-",
                    "-",
                    "-",
                    NOT_COMPARABLE,
                    why or "no learning trials",
                )
            )
        else:
            lo, hi = _wilson(k, n)
            p = float(stats.fisher_exact([[k, n - k], [ref["value"], ref["of"] - ref["value"]]])[1])
            status = NOT_COMPARABLE if partial else self.limit(AGREES if p >= 0.05 else DIFFERS)
            self.rows.append(
                _row(
                    label,
                    physics,
                    f"{ref['value']}/{ref['of']} ({_pct(ref['value'] / ref['of'])})",
                    f"{k}/{n} ({_pct(k / n)}; Wilson 95% {_pct(lo)}-{_pct(hi)})",
                    f"{100 * (k / n - ref['value'] / ref['of']):+.0f} points",
                    f"Fisher exact vs {ref['value']}/{ref['of']}: P = {_p(p)}",
                    status,
                    "; ".join(x for x in (why, conv_note) if x),
                )
            )
        ref = pn["nonsnake_mean_convergence_below_s"]["value"]
        label = "six non-snake robots: mean convergence time under 15 min"
        c = np.asarray(conv_all, float)
        if c.size < 2:
            self.rows.append(
                _row(
                    label,
                    physics,
                    f"< {ref} s",
                    "-",
                    "-",
                    "-",
                    NOT_COMPARABLE,
                    why or "fewer than 2 converged trials",
                )
            )
        else:
            m, s = _mean_sd(c)
            lo, hi = _ci(c)
            st = AGREES if m < ref else DIFFERS if lo > ref else INCONCLUSIVE
            self.rows.append(
                _row(
                    label,
                    physics,
                    f"< {ref} s",
                    f"{m:.0f} s (sd {_f(s, 0)}; 95% CI {lo:.0f}-{hi:.0f})",
                    f"{m - ref:+.0f} s vs the bound",
                    "mean vs the bound (CI wholly above: differs)",
                    NOT_COMPARABLE if partial else self.limit(st),
                    "; ".join(x for x in (why, conv_note) if x),
                )
            )

        # snake has no good gait (qualitative: its best landscape velocity against the others')
        label = "snake-4 has no good gait (best landscape velocity, qualitative)"
        best = {r: g.land.best[1] for r, g in by_robot.items() if g.land is not None}
        if "snake-4" not in best or len(best) < 2:
            why = (
                self.lacks(physics, ["snake-4"], "the snake-4")
                if "snake-4" not in best
                else "no other robot"
            )
            self.rows.append(
                _row(label, physics, "no good gait", "-", "-", "-", NOT_COMPARABLE, why)
            )
        else:
            sn = best.pop("snake-4")
            st, med, slowest = snake_gait_status(sn, list(best.values()))
            self.rows.append(
                _row(
                    label,
                    physics,
                    "no good gait",
                    f"best {sn:.4f} m/s; other robots' best: median {med:.4f}, "
                    f"slowest {slowest:.4f}",
                    f"{sn / med:.0%} of the median",
                    "slowest robot and < 50% of the median",
                    st,
                    "qualitative: no test",
                )
            )

        # wheeled faster than legged
        label = "wheeled (two-wheeler) faster than legged robots (learned window velocity)"
        legged = [r for r in LEGGED if r in by_robot]
        g2 = by_robot.get("two-wheeler")
        if g2 is None or not legged:
            why = (
                self.lacks(physics, ["two-wheeler"], "the two-wheeler")
                if g2 is None
                else self.lacks(physics, LEGGED, "the legged robots")
            )
            self.rows.append(_row(label, physics, "yes", "-", "-", "-", NOT_COMPARABLE, why))
        else:

            def learned(g):
                rows = [r for s in LEARNING for r in self.main_rows(g, s)]
                return np.array([g.trials[r]["velocity"] for r in rows])

            vw = learned(g2)
            vl = {r: learned(by_robot[r]) for r in legged}
            vl = {r: v for r, v in vl.items() if v.size}
            if vw.size < 2 or not vl or min(v.size for v in vl.values()) < 2:
                self.rows.append(
                    _row(
                        label,
                        physics,
                        "yes",
                        "-",
                        "-",
                        "-",
                        NOT_COMPARABLE,
                        "fewer than 2 learning trials",
                    )
                )
            else:
                fastest = max(vl, key=lambda r: vl[r].mean())
                p, st = _greater(vw, vl[fastest])
                self.rows.append(
                    _row(
                        label,
                        physics,
                        "yes",
                        f"two-wheeler {vw.mean():.4f} vs fastest legged ({fastest}) "
                        f"{vl[fastest].mean():.4f} m/s, P = {_p(p)}",
                        f"{vw.mean() - vl[fastest].mean():+.4f} m/s",
                        "Welch t, one-sided (two-wheeler > fastest legged)",
                        self.limit(st),
                        "; ".join(
                            x
                            for x in (
                                f"{len(legged)} of {len(LEGGED)} legged robots in the sweep"
                                if len(legged) < len(LEGGED)
                                else "",
                                note,
                            )
                            if x
                        ),
                    )
                )

        # 8-active quadrupedal converges in 12 min on average in simulation (Sec. 4.2)
        ref = pn["quadrupedal_sim_convergence_s"]["value"]
        label = "quadrupedal (8 active): mean simulated convergence time (s)"
        g = by_robot.get("quadrupedal")
        rows = [r for s in LEARNING for r in self.main_rows(g, s)] if g is not None else []
        if g is None or g.land is None or not rows:
            why = (
                self.lacks(physics, ["quadrupedal"], "the 8-active quadrupedal")
                if g is None
                else "no learning trials"
            )
            self.rows.append(_row(label, physics, f"{ref}", "-", "-", "-", NOT_COMPARABLE, why))
        else:
            c = self.conv(g, rows)
            m, s = _mean_sd(c)
            status, test, _ = _status_one_sample(c, ref)
            self.rows.append(
                _row(
                    label,
                    physics,
                    f"{ref} (strategy not stated)",
                    f"{_f(m, 0)} (sd {_f(s, 0)}), {c.size}/{len(rows)} converged, both strategies",
                    f"{m - ref:+.0f} s" if c.size else "-",
                    test,
                    self.limit(status),
                    "; ".join(x for x in (note, _ground_truth_doubt([g])) if x),
                )
            )


# -- the report -----------------------------------------------------------------------------------


def _load(sweep_dir: Path):
    from mjx_atron.study.results import RunFolderError, load_run

    try:
        res = load_run(sweep_dir)
    except RunFolderError as e:
        raise ReportError(str(e)) from None
    except (OSError, json.JSONDecodeError, KeyError, ValueError) as e:
        raise ReportError(f"{sweep_dir}: cannot read the sweep folder: {e}") from None
    if not hasattr(res, "manifest"):
        raise ReportError(f"{sweep_dir} is a run folder, not a sweep folder (no sweep.json)")
    return res


def _cells(sweep) -> list[dict]:
    out = []
    for c in sweep.cells:
        out.append(
            {
                "cell": int(c["cell"]),
                "robot": c["robot"],
                "physics": c["physics"],
                "strategy": c["strategy"],
                "alpha": float(c["alpha"]),
                "epsilon": float(c["epsilon"]),
                "q_init": c.get("q_init", "") or "",
                "trials": int(c["trials"]),
                "group": c.get("group") or f"{c['robot']}__{c['physics']}",
            }
        )
    return out


def write_report(
    sweep_dir,
    out_dir=None,
    landscape_limit: int = 729,
    landscape_periods: int = 3,
    landscape_repeats: int = 2,
    log=_log_default,
    engine: str = "jax",
) -> Path:
    """Write the report of a sweep folder into out_dir (default sweep_dir/report); returns it.

    Refuses (ReportError) an out_dir that exists. Landscapes are read from, or computed into,
    sweep_dir/landscapes/ (computing runs physics with `engine`: minutes on a CPU).
    """
    from mjx_atron.sim.morphology import MorphologyError, parse_morphology

    t_start = time.perf_counter()
    sweep_dir = Path(sweep_dir)
    out_dir = Path(out_dir) if out_dir is not None else sweep_dir / "report"
    if out_dir.exists():
        raise ReportError(f"report folder {out_dir} already exists; choose a new --out")
    if not sweep_dir.is_dir():
        raise ReportError(f"{sweep_dir} is not a folder")
    sweep = _load(sweep_dir)
    man = sweep.manifest
    paper = load_paper_numbers()
    cells = _cells(sweep)
    minutes = float(man.get("minutes", 0.0))
    period_s = float(man.get("period_s", PERIOD_S))
    missing: list[str] = []

    # groups: runs, morphologies, landscapes, per-trial analysis
    groups: list[Group] = []
    for name, run in sweep.runs.items():
        cfg = dict(run.meta.get("config", {}), landscape_engine=engine)
        try:
            morph = parse_morphology(cfg["morphology"])
        except (KeyError, MorphologyError) as e:
            missing.append(f"group {name}: no readable morphology in run.json ({e}); left out")
            continue
        n_periods = int(run.reward.shape[1])
        if n_periods == 0:
            missing.append(f"group {name}: no periods recorded yet; left out")
            continue
        g = Group(
            name=name,
            run=run,
            robot=run.robot,
            physics=str(cfg.get("physics", "realistic")),
            morph=morph,
            n_periods=n_periods,
            period_s=run.period_s,
            window=_window(minutes, n_periods, run.period_s, paper["fig4_window_min"]["value"]),
        )
        if run.meta.get("status") != "complete":
            missing.append(
                f"group {name} is {run.meta.get('status', 'incomplete')}: "
                f"{n_periods} of {cfg.get('n_periods', '?')} periods"
            )
        _prepare_landscape(
            g, sweep_dir, cfg, landscape_limit, landscape_periods, landscape_repeats, log
        )
        _analyse_trials(g)
        groups.append(g)
    groups.sort(key=lambda g: (_robot_key(g.robot), g.physics))
    for gname, info in man.get("groups", {}).items():
        if gname not in sweep.runs:
            missing.append(
                f"group {gname} has no run folder yet (manifest status: "
                f"{info.get('status', 'pending')})"
            )
    by_name = {g.name: g for g in groups}
    cell_rows = [_cell_summary(by_name.get(c["group"]), c) for c in cells]

    out_dir.mkdir(parents=True)
    doc = Doc()
    figures: list[str] = []
    _section_setup(doc, sweep, groups, cells, missing, man)
    _section_landscapes(doc, groups, out_dir, figures)
    _section_maps(doc, groups, cells, out_dir, figures)
    _section_traces(doc, groups, cells, out_dir, figures)
    _section_mean_velocity(doc, groups, cells, out_dir, figures)
    fig4 = _section_bars(doc, groups, cells, minutes, out_dir, figures)
    table1 = _section_transitions(doc, groups, cells, paper)
    _section_heatmaps(doc, groups, cell_rows, out_dir, figures)
    comparer = Comparison(groups, cells, minutes, paper)
    comparison = comparer.build()
    _section_paper(doc, comparison, paper, len(comparer.not_run), len(comparer.planned))
    _section_physics(doc, groups, cells)

    glance = {}
    for r in comparison:
        glance[r["status"]] = glance.get(r["status"], 0) + 1
    title = f"Sweep report: {man.get('name', sweep_dir.name)}"
    intro = [
        f"Folder `{sweep_dir}`; generated {time.strftime('%Y-%m-%d %H:%M:%S')} by "
        f"`mjx_atron.analysis.report` in {time.perf_counter() - t_start:.0f} s.",
        "Ground truth: each robot's controller landscape; its optimal set defines convergence. "
        f"Controller changes lasting {MAX_BLIP} periods or less are censored (as in the paper).",
    ]
    (out_dir / "report.md").write_text(render_markdown(doc, title, intro))
    (out_dir / "report.html").write_text(render_html(doc, title, intro, out_dir, glance))

    with open(out_dir / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for row in cell_rows:
            w.writerow({k: ("" if v is None else v) for k, v in _clean(row).items()})
    summary = {
        "format": FORMAT,
        "sweep": {
            "name": man.get("name"),
            "path": str(sweep_dir),
            "minutes": minutes,
            "n_periods": man.get("n_periods"),
            "period_s": period_s,
            "status": man.get("status"),
            "wall_s": man.get("wall_s"),
        },
        "definitions": {
            "max_blip": MAX_BLIP,
            "initial_phase_periods": INIT_PERIODS,
            "convergence_time_s": "(convergence period + 1) * period_s, from the trial's start",
            "optimal_set": f"landscape controllers within {TOLERANCE:.0%} of the best",
        },
        "landscapes": {
            g.name: (
                None
                if g.land is None
                else {
                    "robot": g.robot,
                    "physics": g.physics,
                    "method": g.land.method,
                    "origin": g.land.origin,
                    "controllers_evaluated": len(g.land.controllers),
                    "controller_space": g.land.space,
                    "best": g.land.best[0],
                    "best_velocity": g.land.best[1],
                    "optimal": g.land.optimal_letters,
                    "files": [str(p) for p in g.land.files],
                }
            )
            for g in groups
        },
        "landscape_notes": {g.name: g.land_note for g in groups if g.land_note},
        "landscape_check": {g.name: g.check for g in groups},
        "window_min": {g.name: list(g.window) for g in groups},
        "cells": cell_rows,
        "trials": [
            {k: v for k, v in t.items() if k != "transitions"}
            | {"transitions": [list(x) for x in t["transitions"]]}
            for g in groups
            for t in g.trials
        ],
        "transitions": table1,
        "fig4": fig4,
        "paper_comparison": comparison,
        "missing": missing,
        "figures": figures,
    }
    (out_dir / "summary.json").write_text(json.dumps(_clean(summary), indent=1) + "\n")
    log(f"report written to {out_dir} ({time.perf_counter() - t_start:.0f} s)")
    return out_dir


def _prepare_landscape(g: Group, sweep_dir: Path, cfg: dict, limit, periods, repeats, log):
    csv_path, json_path = landscape_paths(sweep_dir, g.robot, g.physics)
    # the controllers the trials ended on: added to a sampled landscape
    extra = []
    if g.k and g.n_periods:
        codes = an.controller_codes(g.run.q, g.active_idx)
        for i, t in enumerate(g.run.trials):
            start = 0 if t.get("q_init") else INIT_PERIODS
            if codes.shape[1] > start:
                last = an.censor_blips(codes[i, start:], MAX_BLIP)[-1]
                extra.append(an.code_to_letters(int(last), g.k))
    extra = sorted(set(extra))
    if csv_path.is_file() and json_path.is_file():
        try:
            land, meta = read_landscape_cache(csv_path, json_path, g.k)
            if "morphology" in meta and meta["morphology"] != g.morph.to_dict():
                raise ValueError("it was computed for a different morphology")
            lacks = [] if land.enumerated else sorted(set(extra) - set(land.controllers))
            if lacks:  # (an earlier report's trials had not ended there yet)
                raise ValueError(f"it lacks {len(lacks)} controller(s) the trials ended on, "
                                 f"e.g. {lacks[0]}")  # fmt: skip
            g.land = land
            g.land_note = f"read from the cache `{csv_path.relative_to(sweep_dir)}`"
            other = _cache_settings_differ(
                land, g.k, limit, periods, repeats, meta.get("sample_size")
            )
            if other:  # hours of compute, maybe: used and said so, never replaced unasked
                g.land_note += (f"; it was computed with other settings ({other}): remove "
                                f"`{csv_path.name}` and `{json_path.name}` to compute it with "
                                f"these")  # fmt: skip
                log(f"{g.name}: the cached landscape was computed with other settings: {other}")
            return
        except (ValueError, KeyError, OSError) as e:
            g.land_note = f"the cached landscape was not used ({e}); recomputed. "
            log(f"{g.name}: cached landscape not used: {e}")
    space = 3**g.k
    what = f"all {space}" if space <= limit else f"{limit} sampled + {len(extra)} final"
    log(
        f"computing the landscape of {g.robot} ({g.physics}): {what} controllers x "
        f"{repeats} repeats x {periods} periods (cached in {csv_path.parent}) ..."
    )
    land, note = _landscape_into_cache(
        g.morph, g.physics, cfg, limit, extra, periods, repeats, g.active_names, sweep_dir, log
    )
    g.land = land
    g.land_note += note


def _cache_settings_differ(land: GroundTruth, k: int, limit, periods, repeats,
                           sample_size=None) -> str:  # fmt: skip
    """How a cached landscape falls short of, or differs from, the settings asked ('' where it
    does not): more repeats or a larger sample than asked are not flagged.
    """
    from mjx_atron.study.landscape import sampled_codes

    out = []
    if land.periods != periods:
        out.append(f"{land.periods} periods a run, not {periods}")
    if land.repeats < repeats:
        out.append(f"{land.repeats} repeats, fewer than the {repeats} asked")
    if not land.enumerated:
        if 3**k <= limit:
            out.append(f"a sample of the {3**k} controllers, not all of them")
        elif sample_size is not None:
            if int(sample_size) < limit:
                out.append(f"a sample of {sample_size} controllers, fewer than the {limit} asked")
        elif not set(sampled_codes(k, limit).tolist()) <= set(land.codes.tolist()):
            # a cache from before sample_size was recorded
            out.append(f"not the sample of {limit} that --landscape-limit {limit} draws")
    return "; ".join(out)


def _landscape_into_cache(morph, physics, cfg, limit, extra, periods, repeats, active, sweep_dir,
                          log):  # fmt: skip
    """Compute a landscape and cache it in sweep_dir/landscapes: (landscape or None, a note)."""
    from mjx_atron.study.landscape import CheckpointError, checkpoint_files

    csv_path, json_path = landscape_paths(sweep_dir, morph.name, physics)
    # An interrupted computation (a GPU call's time limit, say) continues from here next time.
    partial = landscape_checkpoint(sweep_dir, morph.name, physics)
    try:
        partial.parent.mkdir(parents=True, exist_ok=True)
        checkpoint = partial
    except OSError:
        checkpoint = None  # a read-only folder: computed all the same, and not cached (below)
    try:
        land = _compute_landscape(morph, physics, cfg, limit, extra, periods, repeats,
                                  checkpoint=checkpoint, log=log)  # fmt: skip
    except CheckpointError as e:  # hours of compute, maybe: kept, never overwritten unasked
        log(f"{morph.name} ({physics}): {e}")
        return None, f"could not be computed: {e}; {_stale_checkpoint_hint(partial)}"
    except Exception as e:  # noqa: BLE001 - the report renders without a landscape, saying why
        log(f"{morph.name} ({physics}): landscape failed: {e}")
        return None, f"could not be computed: {type(e).__name__}: {e}"
    note = f"computed now in {land.wall_s:.0f} s" + (
        f" over {land.calls} calls" if land.calls > 1 else ""
    )
    extra_meta = {
        "active_modules": active,
        "extras": extra if not land.enumerated else [],
        "sample_size": None if land.enumerated else limit,
        "config": {k: cfg.get(k) for k in ("period_s", "settle_s", "reward", "timestep")},
        "morphology": morph.to_dict(),
    }
    try:
        write_landscape_cache(land, csv_path, json_path, extra_meta)
        # A sampled one keeps its sample's checkpoint: trials that end on controllers it lacks
        # (a report of an unfinished sweep was cached) add just those later.
        for f in checkpoint_files(partial)[0 if land.enumerated else 1 :]:
            f.unlink(missing_ok=True)
        land.files = (csv_path, json_path)
        note += f" and cached in `{csv_path.relative_to(sweep_dir)}`"
    except OSError as e:
        note += f"; could not cache it ({e.strerror})"
    return land, note


def _stale_checkpoint_hint(partial: Path) -> str:
    from mjx_atron.study.landscape import checkpoint_files

    extras = checkpoint_files(partial)[1]
    also = f" and `{extras.name}` beside it" if extras.exists() else ""
    return (f"it is kept: rerun with its settings (e.g. `--landscape-limit`) to continue it, or "
            f"remove it{also} to start anew")  # fmt: skip


def _sample_into_checkpoint(morph, physics, cfg, limit, periods, repeats, sweep_dir, log) -> str:
    """Compute the sample of a sampled landscape into its checkpoint in sweep_dir/landscapes,
    where the report's landscape continues from it: a note saying what was done.
    """
    from mjx_atron.study import landscape as ls

    partial = landscape_checkpoint(sweep_dir, morph.name, physics)
    before = ls.checkpoint_progress(partial)
    partial.parent.mkdir(parents=True, exist_ok=True)
    args = dict(periods=periods, repeats=repeats, limit=limit, config=_trial_config(cfg), log=log)
    try:
        wall = ls.precompute_sample(morph, physics, checkpoint=partial, **args)
    except ls.CheckpointError as e:
        raise ReportError(f"{e}; {_stale_checkpoint_hint(partial)}") from None
    if before and before[0] == before[1]:  # (of these settings, or it would have raised)
        return f"its sample of {limit} is computed already (`{partial.name}`)"
    return f"its sample of {limit} is computed ({wall:.0f} s of compute) in `{partial.name}`"


def prepare_landscapes(
    sweep_dir,
    landscape_limit: int = 729,
    landscape_periods: int = 3,
    landscape_repeats: int = 2,
    log=_log_default,
    groups: list[str] | None = None,
    engine: str = "jax",
) -> list[str]:
    """Compute the ground truth of every group in a sweep folder's sweep.toml into its
    landscapes/ cache, whether the group has run yet or not, so that the report only reads it.

    A group whose 3^k controllers exceed landscape_limit gets its uniform sample of
    landscape_limit controllers computed into the landscape's checkpoint: the report continues
    from it, adding the controllers its trials ended on. groups: those groups (ROBOT__PHYSICS)
    alone, e.g. to use two CPU cores with two processes. Returns one line per group saying what
    was done.
    """
    from mjx_atron.sim.model import PRESETS
    from mjx_atron.study.sweep import SweepError, load_sweep

    sweep_dir = Path(sweep_dir)
    if not (sweep_dir / "sweep.json").is_file() or not (sweep_dir / "sweep.toml").is_file():
        raise ReportError(f"{sweep_dir} is not a sweep folder (no sweep.json and sweep.toml)")
    try:
        sweep = load_sweep(sweep_dir / "sweep.toml")
    except SweepError as e:
        raise ReportError(str(e)) from None
    in_sweep = sweep.groups()
    unknown = sorted(set(groups or ()) - set(in_sweep))
    if unknown:
        raise ReportError(f"no group {', '.join(unknown)} in {sweep_dir / 'sweep.toml'} (its "
                          f"groups: {', '.join(in_sweep)})")  # fmt: skip
    lines = []
    for name, cells in in_sweep.items():
        morph, physics = sweep.morphologies[cells[0].robot], cells[0].physics
        if groups is not None and name not in groups:
            continue
        csv_path, json_path = landscape_paths(sweep_dir, morph.name, physics)
        active = morph.active_names
        space = 3 ** len(active)
        if csv_path.is_file() and json_path.is_file():
            lines.append(f"{name}: cached already")
            continue
        cfg = {"period_s": sweep.period_s, "settle_s": sweep.settle_s, "reward": sweep.reward,
               "timestep": PRESETS[physics].timestep, "landscape_engine": engine}  # fmt: skip
        if space > landscape_limit:
            log(f"computing the sample of the landscape of {morph.name} ({physics}): "
                f"{landscape_limit} of {space} controllers x {landscape_repeats} repeats x "
                f"{landscape_periods} periods ...")  # fmt: skip
            note = _sample_into_checkpoint(morph, physics, cfg, landscape_limit, landscape_periods,
                                           landscape_repeats, sweep_dir, log)  # fmt: skip
            lines.append(f"{name}: 3^{len(active)} = {space} controllers > {landscape_limit}: "
                         f"{note}; the report adds the controllers its trials end on")  # fmt: skip
            continue
        log(f"computing the landscape of {morph.name} ({physics}): all {space} controllers x "
            f"{landscape_repeats} repeats x {landscape_periods} periods ...")  # fmt: skip
        land, note = _landscape_into_cache(morph, physics, cfg, landscape_limit, [],
                                           landscape_periods, landscape_repeats, active,
                                           sweep_dir, log)  # fmt: skip
        lines.append(f"{name}: {note}")
        if land is None:
            raise ReportError(f"{name}: the landscape {note}")
    return lines


# -- sections -------------------------------------------------------------------------------------


def _fmt_q(q) -> str:
    if not q:
        return "initial phase (each action once)"
    if isinstance(q, str):
        return f"[{q.replace(' ', ', ')}]"
    return "[" + ", ".join(f"{v:g}" for v in q) + "]"


def _section_setup(doc, sweep, groups, cells, missing, man):
    doc.h2(SECTIONS[0])
    desc = ""
    toml = Path(sweep.path) / "sweep.toml"
    if toml.is_file():
        try:
            desc = tomllib.loads(toml.read_text()).get("description", "")
        except (tomllib.TOMLDecodeError, OSError):
            desc = ""
    n_trials = sum(len(g.trials) for g in groups)
    physics = sorted({c["physics"] for c in cells})
    strategies = sorted({c["strategy"] for c in cells}, key=_strategy_key)
    env = man.get("environment") or next(
        (g.run.meta.get("environment") for g in groups if g.run.meta.get("environment")), {}
    )
    rows = [
        ["sweep", f"`{man.get('name', '?')}`" + (f": {desc}" if desc else "")],
        ["status", str(man.get("status", "?"))],
        [
            "trials",
            f"{n_trials} recorded of {man.get('n_trials', '?')} planned, in {len(cells)} cells "
            f"and {len(man.get('groups', {}))} (robot, physics) groups",
        ],
        [
            "trial length",
            f"{man.get('minutes', '?')} min = {man.get('n_periods', '?')} periods of "
            f"{man.get('period_s', '?')} s ({_f(man.get('trial_hours'), 1)} trial-hours)",
        ],
        ["seed", str(man.get("seed", "?"))],
        ["physics presets", ", ".join(physics)],
        ["strategies", ", ".join(strategies)],
        ["ALPHA values", ", ".join(f"{a:g}" for a in sorted({c["alpha"] for c in cells}))],
        [
            "EPSILON values",
            ", ".join(f"{e:g}" for e in sorted({c["epsilon"] for c in cells})) + " (random: 1)",
        ],
        ["ran for", _ran_for_text(man)],
        ["command", f"`{man['command']}`" if man.get("command") else "-"],
        [
            "device",
            f"{env.get('device', '?')} ({env.get('platform', '?')}, "
            f"{env.get('device_count', '?')} device(s))",
        ],
        ["resumed", _resumes_text(man.get("resumes"), env)],
        [
            "versions",
            ", ".join(
                f"{k} {env[k]}"
                for k in ("mjx_atron", "python", "jax", "mujoco", "mujoco_mjx")
                if k in env
            )
            + (f"; git {str(env.get('git_commit'))[:12]}" if env.get("git_commit") else "")
            + (" with uncommitted changes" if env.get("git_dirty") else "")
            + (f"; source {env['source_digest']}" if env.get("source_digest") else ""),
        ],
    ]
    doc.table(["", ""], rows)
    grows = []
    for g in groups:
        timing = g.run.meta.get("timing", {})
        info = man.get("groups", {}).get(g.name, {})
        grows.append(
            [
                g.robot,
                g.physics,
                f"{g.morph.n_modules} ({g.k} active: {', '.join(g.active_names)})",
                str(len(g.trials)),
                f"{g.n_periods}",
                str(g.run.meta.get("status", "?")),
                _group_wall(g.run.meta, timing.get("wall_s", info.get("wall_s"))),
                _f(timing.get("compile_s", info.get("compile_s")), 0),
                _f(timing.get("steps_per_s"), 0, thousands=True),
                _packed_with(g.run.meta.get("pack"), g.name),
            ]
        )
    doc.table(
        [
            "robot",
            "physics",
            "modules",
            "trials",
            "periods",
            "status",
            "wall s",
            "compile s",
            "physics steps/s",
            "run in one world with",
        ],
        grows,
    )
    if any(g.run.meta.get("resumes") for g in groups):
        doc.note(
            "A resumed group's compile time and physics steps/s are those of its last call, "
            "which ran the periods from where the one before it stopped; its wall time is the "
            "sum over the calls that ran it, each up to its last chunk written, where the folder "
            "recorded them (folders started before calls were timed keep the last call's only). "
            "'-': the last call ran none of the group's periods (it only joined the chunks the "
            "call before it had written, when that one was stopped before it could)."
        )
    cell_tab = [
        [
            str(c["cell"]),
            c["robot"],
            c["physics"],
            c["strategy"],
            f"{c['alpha']:g}",
            f"{c['epsilon']:g}",
            _fmt_q(c["q_init"]),
            str(c["trials"]),
        ]
        for c in cells
    ]
    doc.h3("Cells")
    doc.table(
        ["cell", "robot", "physics", "strategy", "ALPHA", "EPSILON", "initial Q", "trials"],
        cell_tab,
    )
    for m in missing:
        doc.note(m)


def _calls_wall(calls: list[dict]) -> float:
    """The wall time of a run.json's or sweep.json's "calls", summed."""
    return sum(float(c.get("wall_s") or 0.0) for c in calls)


def _ran_for_text(man: dict) -> str:
    """The sweep's wall time: the sum over its timed commands (sweep.json's "calls"), or, in a
    folder from before commands were timed, its last command's, said to be that.
    """
    calls, wall, resumes = man.get("calls"), man.get("wall_s"), man.get("resumes")
    if calls:
        text = f"{_calls_wall(calls):.0f} s wall-clock" + (
            f" over {len(calls)} commands" if len(calls) > 1 else ""
        )
        untimed = int(man.get("untimed_commands") or 0)
        if untimed:
            text += (f", and {untimed} earlier command{'s' if untimed > 1 else ''} not timed "
                     "(run before commands were timed)")  # fmt: skip
        return text
    if not isinstance(wall, int | float):
        n = len(resumes or []) + 1
        unfinished = "" if man.get("status") == "complete" else ", and it has not finished"
        return (f"unknown: not recorded (its {n} command{'s' if n > 1 else ''} ran before "
                f"commands were timed{unfinished})")  # fmt: skip
    if resumes:
        return f"{wall:.0f} s wall-clock in the last of {len(resumes) + 1} commands"
    return f"{wall:.0f} s wall-clock"


def _group_wall(meta: dict, last_wall) -> str:
    """A group's wall time: summed over the calls that ran it where run.json has them (with
    what earlier, untimed calls ran), else the last call's, said to be that where resumed.
    """
    calls = meta.get("calls")
    untimed = int(meta.get("untimed_trial_periods") or 0)
    if calls:
        text = f"{_calls_wall(calls):.0f}"
        if len(calls) == 1 and not untimed:
            return text
        text += f" ({len(calls)} call{'s' if len(calls) > 1 else ''}"
        if untimed:
            text += f"; {untimed:,} trial-periods before them untimed"
        return text + ")"
    resumes = meta.get("resumes")
    return _f(last_wall, 0) + (f" (last of {len(resumes) + 1} calls)" if resumes else "")


def _resumes_text(resumes: list[dict] | None, start: dict | None = None) -> str:
    """The sweep.json's resumes in a line: how many, when, on which devices, and whether the
    package's source (results.source_digest) was the start's throughout.
    """
    if resumes is None:
        return "not recorded (a folder from before resumes were recorded)"
    if not resumes:
        return "never (one uninterrupted command)"
    devices: dict[str, int] = {}
    for r in resumes:
        d = (r.get("environment") or {}).get("device", "?")
        devices[d] = devices.get(d, 0) + 1
    dates = [str(r.get("date", "?")) for r in resumes]
    if len(resumes) == 1:
        text = f"once ({dates[0]}), on {next(iter(devices))}"
    else:
        # "2 on NVIDIA H200, 1 on NVIDIA H100", not "H200 x2", which reads as two GPUs at once
        where = (f"all on {next(iter(devices))}" if len(devices) == 1
                 else ", ".join(f"{n} on {d}" for d, n in devices.items()))  # fmt: skip
        text = f"{len(resumes)} times ({dates[0]} to {dates[-1]}), {where}"
    digests = [(start or {}).get("source_digest")]
    digests += [(r.get("environment") or {}).get("source_digest") for r in resumes]
    if all(digests):
        if len(set(digests)) == 1:
            return text + "; the same source throughout"
        return text + f"; the source changed between them ({', '.join(dict.fromkeys(digests))})"
    if any(digests):
        return text + "; source digests recorded for some of them only"
    return text


def _section_landscapes(doc, groups, out_dir, figures):
    doc.h2(SECTIONS[1])
    doc.p(
        "Each controller (one action per active module) is run from the settled robot; the "
        "first period is dropped as the transient, and the robot is turned to a random heading "
        f"for each repeat. The optimal set is every controller within {TOLERANCE:.0%} of the "
        "best mean velocity; it defines convergence."
    )
    if not groups:
        doc.note("The sweep has no recorded groups: no landscape.")
        return
    rows, tight = [], []
    for g in groups:
        land = g.land
        if land is None:
            rows.append([g.robot, g.physics, "-", "-", "-", "-", "-", "-", g.land_note])
            continue
        ends = [t["final_controller"] for t in g.trials if t["final_controller"]]
        in_opt = sum(bool(t["final_in_optimal"]) for t in g.trials)
        opt = land.optimal_letters
        how = (
            f"enumerated: all {land.space}"
            if land.enumerated
            else f"sampled: {len(land.controllers)} of {land.space} (uniform sample plus the "
            "final controllers of the trials)"
        )
        edge, close = _edge(land)
        if close:
            tight.append(f"{g.robot} ({g.physics})")
        rows.append(
            [
                g.robot,
                g.physics,
                how,
                f"`{land.best[0]}` {land.best[1]:.4f} m/s",
                edge,
                f"{len(opt)}: "
                + ", ".join(f"`{c}`" for c in opt[:12])
                + (" ..." if len(opt) > 12 else ""),
                f"{land.periods} x {land.repeats}",
                f"{in_opt} of {len(ends)} trials",
                g.land_note,
            ]
        )
    doc.table(
        [
            "robot",
            "physics",
            "controllers",
            "best",
            "fastest outside the set",
            "optimal set",
            "periods x repeats",
            "ended in the optimal set",
            "source",
        ],
        rows,
    )
    _landscape_check_table(doc, groups, out_dir, figures)
    if tight:
        doc.note(
            "The edge of the optimal set lies within the landscape's noise for "
            f"{', '.join(tight)}: the fastest controller outside the set and the slowest "
            "inside it are less than one sd (over periods and repeats) apart, so which of "
            "them count as converged rests on noise. More repeats would sharpen it: delete "
            "the cached landscape and run `mjx-atron report FOLDER --landscape-repeats N`."
        )


def landscape_check(g: Group) -> dict | None:
    """The landscape against the trials: each controller the trials held HELD_PERIODS periods in
    a row, over at least HELD_MIN_PERIODS such periods of HELD_MIN_TRIALS trials, beside its
    landscape velocity.

    A controller disagrees when the two differ by more than TOLERANCE of the landscape's best;
    a disagreeing one would join (leave) the optimal set when its held velocity is (not) within
    TOLERANCE of that best.
    """
    if g.land is None or g.executed is None:
        return None
    h, land = an.held_velocity(g.executed, g.run.reward, g.period_s, HELD_PERIODS), g.land
    best = land.best[1]
    enough = (h["n_periods"] >= HELD_MIN_PERIODS) & (h["n_trials"] >= HELD_MIN_TRIALS)
    rows, unevaluated = [], 0
    for j in np.flatnonzero(enough):
        code = int(h["code"][j])
        lv = float(land.velocity_of(code))
        if not np.isfinite(lv):
            unevaluated += 1
            continue
        held = float(h["mean_velocity"][j])
        optimal = bool(np.isin(code, land.optimal_codes))
        within = bool(held >= (1.0 - TOLERANCE) * best)
        disagrees = bool(abs(held - lv) > TOLERANCE * best)
        rows.append(
            {
                "controller": an.code_to_letters(code, g.k),
                "n_periods": int(h["n_periods"][j]),
                "n_trials": int(h["n_trials"][j]),
                "held_velocity": held,
                "held_std": float(h["std_velocity"][j]),
                "landscape_velocity": lv,
                "disagrees": disagrees,
                "optimal": optimal,
                "would_join": disagrees and within and not optimal,
                "would_leave": disagrees and optimal and not within,
            }
        )
    rows.sort(key=lambda r: -abs(r["held_velocity"] - r["landscape_velocity"]))
    return {
        "held_periods": HELD_PERIODS,
        "min_periods": HELD_MIN_PERIODS,
        "min_trials": HELD_MIN_TRIALS,
        "controllers": rows,
        "too_few": int((~enough).sum()),
        "not_in_landscape": unevaluated,
    }


def _landscape_check_table(doc, groups, out_dir, figures):
    checks = [(g, g.check) for g in groups]
    checks = [(g, c) for g, c in checks if c is not None]
    if not checks:
        return
    doc.p(
        "**The landscape against the trials.** A landscape runs each controller from the settled "
        "spawn pose; a learning robot reaches it from wherever its history has brought it. For "
        f"every controller the trials' modules executed (exploration included) {HELD_PERIODS} "
        f"or more periods in a row, over at least {HELD_MIN_PERIODS} such periods of "
        f"{HELD_MIN_TRIALS} or more trials, the table "
        f"sets its mean velocity from the {HELD_PERIODS}th period in a row on beside the "
        "landscape's. It "
        f"disagrees where the two differ by more than {TOLERANCE:.0%} of the landscape's best. "
        "Held controllers are the ones learners preferred, so the sample leans to the fast ones; "
        "where it disagrees and a controller would change sides of the optimal set's edge, "
        "convergence (to the landscape's set) is not the gait the robot met."
    )
    unchecked = [f"{g.robot} ({g.physics})" for g, c in checks if not c["controllers"]]
    checks = [(g, c) for g, c in checks if c["controllers"]]
    if not checks:
        doc.note(
            f"No controller was held {HELD_PERIODS} periods in a row often enough to be checked "
            "in any group (the trials are short, or their modules kept changing actions)."
        )
        return
    rows = []
    for g, c in checks:
        dis = [r for r in c["controllers"] if r["disagrees"]]
        moves = [
            f"`{r['controller']}` would {'join' if r['would_join'] else 'leave'}"
            for r in c["controllers"]
            if r["would_join"] or r["would_leave"]
        ]
        rows.append(
            [
                g.robot,
                g.physics,
                str(len(c["controllers"])),
                str(len(c["controllers"]) - len(dis)),
                "; ".join(
                    f"`{r['controller']}` {r['held_velocity']:.4f} against "
                    f"{r['landscape_velocity']:.4f} ({r['n_periods']} periods, "
                    f"{r['n_trials']} trials)"
                    for r in dis[:4]
                )
                + (f"; {len(dis) - 4} more" if len(dis) > 4 else "")
                or "-",
                ", ".join(moves) or "-",
            ]
        )
    doc.table(
        [
            "robot",
            "physics",
            "controllers held",
            "agree",
            "disagree: held against landscape (m/s)",
            "optimal set by held velocity",
        ],
        rows,
    )
    if unchecked:
        doc.note(f"Nothing held long enough to check in {', '.join(unchecked)}.")
    for g, c in checks:
        dis = [r["controller"] for r in c["controllers"] if r["disagrees"]]
        if not dis:
            continue
        name = fig_held(g, dis[:HELD_FIGURE_LINES], out_dir)
        doc.fig(
            name,
            f"{g.robot} ({g.physics}): velocity of the disagreeing controllers by how long the "
            "trials had held them (points: at least 5 periods), against the landscape (dashed).",
        )
        figures.append(name)


def _ground_truth_doubt(groups: list[Group]) -> str:
    """A note naming the groups whose held controllers cross the optimal set's edge (section 2)."""
    hit = []
    for g in groups:
        check = g.check
        if check and any(r["would_join"] or r["would_leave"] for r in check["controllers"]):
            hit.append(g.robot)
    if not hit:
        return ""
    return (
        f"the trials of {', '.join(hit)} held controllers whose held and landscape velocities "
        "fall on opposite sides of the optimal set's edge (section 2)"
    )


def fig_held(g: Group, controllers: list[str], out_dir: Path) -> str:
    """Velocity by position in the run of the executed controller, against the landscape's."""
    from matplotlib.ticker import MaxNLocator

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
    return _save(fig, out_dir, f"s2-held-{_safe(g.name)}.png")


def _edge(land: GroundTruth) -> tuple[str, bool]:
    """The fastest controller outside the optimal set, and whether the edge is within noise."""
    out = [i for i in land.order() if not land.optimal[i]]
    if not out:
        return "-", False
    i = out[0]
    inside = [j for j in land.order() if land.optimal[j]]
    j = inside[-1]
    best = land.best[1]
    ratio = land.mean_velocity[i] / best if best > 0 else float("nan")
    gap = land.mean_velocity[j] - land.mean_velocity[i]
    close = bool(gap < max(land.std_velocity[i], land.std_velocity[j]))
    text = f"`{land.controllers[i]}` {land.mean_velocity[i]:.4f} m/s ({ratio:.0%} of the best)"
    return text, close


def _main(g: Group, cells, strategies=STRATEGY_ORDER) -> dict:
    gc = [c for c in cells if c["group"] == g.name]
    out = {}
    for s in strategies:
        rows = g.rows(s, set(_main_cells(gc, s)))
        if rows:
            out[s] = rows
    return out


def _main_note(g: Group, cells) -> str:
    gc = [c for c in cells if c["group"] == g.name]
    multi = {s for s in STRATEGY_ORDER if sum(c["strategy"] == s for c in gc) > 1}
    if not multi:
        return ""
    return (
        f"{g.robot} ({g.physics}) has several cells of {', '.join(sorted(multi))}: figures use the "
        "cell with ALPHA 0.1 and EPSILON 0.2 (the paper's), or the first cell."
    )


def _section_maps(doc, groups, cells, out_dir, figures):
    doc.h2(SECTIONS[2])
    doc.p(
        "Robots with 4 active modules: the velocity of every controller on a 9x9 map (the paper's "
        "Fig. 2b; rows: actions of active modules 1 and 3, columns: modules 2 and 4, in the "
        "paper's order), with the censored preferred-controller paths of two typical trials per "
        "learning strategy (around the median convergence time). Other robots: the landscape "
        "ranked by velocity, with the controllers the trials ended on."
    )
    done = False
    for g in groups:
        if g.land is None:
            doc.note(f"{g.robot} ({g.physics}): no landscape, so no map ({g.land_note}).")
            continue
        main = _main(g, cells)
        if g.k == 4 and g.land.enumerated:
            paths = {}
            for s in LEARNING:
                if s in main:
                    paths[s] = [(r, _path_of(g, r)) for r in _typical(g, main[s], 2)]
            if not paths:
                doc.note(f"{g.robot} ({g.physics}): no learning trials, so no paths on the map.")
            name = fig_velocity_map(g, paths, out_dir)
            cap = (
                f"{g.robot} ({g.physics}): landscape velocity map and learned paths "
                "(arrows: transitions of the censored preferred controller)."
            )
        else:
            name = fig_ranked(g, main, out_dir)
            cap = (
                f"{g.robot} ({g.physics}): landscape ranked by velocity; "
                "triangles: final controllers."
            )
        doc.h3(f"{g.robot} ({g.physics})")
        doc.fig(name, cap)
        figures.append(name)
        done = True
    if not done:
        doc.note("No landscape to draw.")
    elif not any(g.k == 4 for g in groups):
        doc.note("The sweep has no robot with 4 active modules, so no 9x9 map (paper Fig. 2b).")


def _section_traces(doc, groups, cells, out_dir, figures):
    doc.h2(SECTIONS[3])
    doc.p(
        "The median-convergence trial of each learning strategy: its velocity in every period, "
        "and as a step line the landscape velocity of its censored preferred controller (the "
        "paper's Fig. 2c/d), labelled with the controller at each transition."
    )
    any_fig = False
    for g in groups:
        main = _main(g, cells, LEARNING)
        if not main:
            continue
        picks = {s: _typical(g, rows, 1)[0] for s, rows in main.items()}
        name = fig_traces(g, picks, out_dir)
        doc.h3(f"{g.robot} ({g.physics})")
        doc.fig(name, f"{g.robot} ({g.physics}): reward traces of typical trials.")
        figures.append(name)
        any_fig = True
        if g.land is None:
            doc.note(f"No landscape for {g.robot} ({g.physics}): no expected-velocity lines.")
    if not any_fig:
        doc.note("The sweep has no normal or accelerated trials.")


def _section_mean_velocity(doc, groups, cells, out_dir, figures):
    doc.h2(SECTIONS[4])
    doc.p(
        "Mean velocity over trials, per minute, per strategy (the paper's Fig. 3); the bars are "
        "the mean ± sd of the convergence time of the converged trials."
    )
    for g in groups:
        main = _main(g, cells)
        if not main:
            continue
        name = fig_mean_velocity(g, main, out_dir)
        doc.h3(f"{g.robot} ({g.physics})")
        doc.fig(name, f"{g.robot} ({g.physics}): mean velocity vs time, convergence bars.")
        figures.append(name)
        note = _main_note(g, cells)
        if note:
            doc.note(note)
    if not groups:
        doc.note("No recorded groups.")
        return
    _ended_table(doc, groups, cells)


SHARE_LEVELS = (0.9, 0.8, 0.7)


def _ended_table(doc, groups, cells):
    """Where the trials ended: the final controller's landscape velocity as a share of the best."""
    rows = []
    for g in groups:
        if g.land is None:
            continue
        for strategy, trial_rows in _main(g, cells).items():
            share = np.array([g.trials[r]["final_share_of_best"] for r in trial_rows])
            if share.size == 0:
                continue
            rows.append(
                [g.robot, g.physics, strategy, str(share.size)]
                + [str(int((share >= s).sum())) for s in SHARE_LEVELS]
                + [f"{np.median(share):.0%}"]
            )
    if not rows:
        return
    doc.p(
        "**Where the trials ended.** Convergence asks for the optimal set (within "
        f"{TOLERANCE:.0%} of the best); the table says how near the rest came: the landscape "
        "velocity of each trial's final controller (censored, as for convergence) as a share of "
        "the landscape's best, counted at three levels."
    )
    doc.table(
        ["robot", "physics", "strategy", "trials"]
        + [f">= {s:.0%} of the best" for s in SHARE_LEVELS]
        + ["median share"],
        rows,
    )


def _window_text(groups, minutes, paper) -> tuple[str, bool]:
    lo, hi = paper["fig4_window_min"]["value"]
    wins = {g.window for g in groups}
    if len(wins) == 1:
        a, b = wins.pop()
        text = f"minutes {a:.3g}-{b:.3g}"
        if a == 0:
            text += " (the whole trial)"
    else:
        text = "the last 10 minutes of each group"
    return text, minutes >= hi


def _section_bars(doc, groups, cells, minutes, out_dir, figures) -> list[dict]:
    paper = load_paper_numbers()
    doc.h2(SECTIONS[5])
    text, full = _window_text(groups, minutes, paper)
    if full:
        doc.p(f"Mean velocity over {text} ± 1 sd over trials (the paper's Fig. 4 window).")
    else:
        doc.p(
            f"Mean velocity over {text} ± 1 sd over trials. The sweep's trials last {minutes:g} "
            f"min, shorter than the paper's 60, so the window is the last 10 minutes (or the whole "
            "trial) instead of the paper's minutes 50-60."
        )
    out = []
    for g in groups:
        for s, rows in _main(g, cells).items():
            v = np.array([g.trials[r]["velocity"] for r in rows])
            m, sd = _mean_sd(v)
            lo, hi = _ci(v)
            out.append(
                {
                    "robot": g.robot,
                    "physics": g.physics,
                    "strategy": s,
                    "n": len(rows),
                    "mean": m,
                    "sd": sd,
                    "ci_lo": lo,
                    "ci_hi": hi,
                }
            )
    if not out:
        doc.note("No trials.")
        return out
    for physics in sorted({r["physics"] for r in out}):
        rows = [r for r in out if r["physics"] == physics]
        name = fig_bars(rows, physics, text, out_dir)
        figures.append(name)
        doc.h3(physics)
        doc.fig(name, f"Velocity per robot and strategy ({physics}), {text}.")
        doc.table(
            ["robot", "strategy", "trials", "mean (m/s)", "sd", "bootstrap 95% CI"],
            [
                [
                    r["robot"],
                    r["strategy"],
                    str(r["n"]),
                    _f(r["mean"]),
                    _f(r["sd"]),
                    f"{_f(r['ci_lo'])} - {_f(r['ci_hi'])}",
                ]
                for r in sorted(
                    rows, key=lambda r: (_robot_key(r["robot"]), _strategy_key(r["strategy"]))
                )
            ],
        )
    return out


def _section_transitions(doc, groups, cells, paper) -> list[dict]:
    doc.h2(SECTIONS[6])
    doc.p(
        "Transitions of the censored preferred controller up to and including the one into the "
        "optimal set, per converged trial; a transition's size is the number of modules whose "
        f"action changed. Changes lasting {MAX_BLIP} periods or less are censored; trials without "
        f"an explicit initial Q are read from period {INIT_PERIODS} on (after the initial phase)."
    )
    out = []
    rows = []
    for g in sorted(groups, key=lambda g: (g.k != 4, _robot_key(g.robot), g.physics)):
        for s, idx in _main(g, cells, LEARNING).items():
            tr = _transition_table(g, idx)
            if tr is None:
                continue
            n = tr["n_transitions"]
            sizes = [tr["size_counts"].get(k, 0) for k in (1, 2, 3, 4)]
            more = sum(v for k, v in tr["size_counts"].items() if k > 4)
            out.append(
                {
                    "group": g.name,
                    "robot": g.robot,
                    "physics": g.physics,
                    "strategy": s,
                    **{k: v for k, v in tr.items()},
                }
            )
            rows.append(
                [
                    f"{g.robot} ({g.physics})",
                    s,
                    f"{tr['n_counted']} of {tr['n_trials']}",
                    f"{_f(tr['mean'], 2)} ({_f(tr['sd'], 2)})",
                    *[
                        (f"{_pct(v / n)} ({v})" if n else "-") if k <= g.k else "n/a"
                        for k, v in zip((1, 2, 3, 4), sizes, strict=True)
                    ],
                    (f"{_pct(more / n)} ({more})" if n else "-") if g.k > 4 else "n/a",
                ]
            )
    for s in LEARNING:
        ref = paper[f"table1_transitions_{s}"]
        sh = paper[f"table1_share_{s}"]
        rows.append(
            [
                "**paper** (4-active quadrupedal)",
                s,
                f"{ref['n']}",
                f"{ref['mean']} ({ref['sd']})",
                *[_pct(sh[str(k)]) for k in (1, 2, 3, 4)],
                "n/a",
            ]
        )
    doc.table(
        [
            "robot",
            "strategy",
            "converged trials counted",
            "transitions per trial, mean (sd)",
            "1-step",
            "2-step",
            "3-step",
            "4-step",
            "5+-step",
        ],
        rows,
    )
    if not out:
        doc.note("No converged learning trials: no transitions to count.")
    return out


def _section_heatmaps(doc, groups, cell_rows, out_dir, figures):
    doc.h2(SECTIONS[7])
    drawn = False
    for g in groups:
        for s in LEARNING:
            mine = [
                c
                for c in cell_rows
                if c["group"] == g.name and c["strategy"] == s and c["n_trials"]
            ]
            if not mine:
                continue
            q0 = mine[0]["q_init"]
            mine = [c for c in mine if c["q_init"] == q0]
            if len({c["alpha"] for c in mine}) < 2 and len({c["epsilon"] for c in mine}) < 2:
                continue
            name = fig_heatmaps(g, s, mine, out_dir)
            doc.h3(f"{g.robot} ({g.physics}), {s}")
            doc.fig(
                name,
                f"{g.robot} ({g.physics}), {s}: final velocity and convergence time per "
                "ALPHA and EPSILON.",
            )
            figures.append(name)
            drawn = True
    if not drawn:
        doc.p(
            "The sweep has no ALPHA x EPSILON grid: every robot and strategy ran with one ALPHA "
            "and one EPSILON (see `sweeps/alpha-epsilon.toml` for a sweep that has one)."
        )


def _section_paper(doc, rows, paper, n_not_run: int, n_planned: int):
    doc.h2(SECTIONS[8])
    if n_not_run:
        doc.p(
            f"**The sweep is unfinished: {n_planned - n_not_run} of its {n_planned} "
            "groups have run.** Rows about the robots still to run are marked not comparable, "
            "a physics preset none of whose groups has run has no rows yet, and rows that pool "
            "robots pool only those that have run."
        )
    doc.p(
        "Every figure the paper gives for its simulations, beside ours. Status: **agrees** (no "
        "significant difference at 5%, or the paper's claim holds significantly), **differs "
        "(significant)**, **differs (qualitative)** (a claim the paper makes without a number, "
        "against ours, untested), **inconclusive** (the claim is neither confirmed nor "
        "contradicted significantly), **not comparable** (the sweep lacks the robot or strategy, "
        "or is shorter than the paper's 60-minute trials). Convergence times are over converged "
        "trials only. The paper's numbers, with their sources, are in "
        "`mjx_atron/paper_numbers.json`."
    )
    counts = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    doc.p("At a glance: " + ", ".join(f"{k}: {n}" for k, n in glance_counts(counts)) + ".")
    doc.table(
        ["result", "physics", "paper", "ours", "difference", "test", "status", "note"],
        [
            [
                r["result"],
                r["physics"],
                r["paper"],
                r["ours"],
                r["difference"],
                r["test"],
                Status(r["status"]),
                r["note"],
            ]
            for r in rows
        ],
    )
    doc.h3("The paper's numbers")
    doc.table(
        ["key", "value", "source"],
        [[f"`{k}`", _paper_value(v), v["source"]] for k, v in paper.items()],
    )


def _paper_value(v: dict) -> str:
    parts = []
    for key in ("value", "mean", "sd", "of", "n", "1", "2", "3", "4"):
        if key in v:
            val = v[key]
            text = ", ".join(map(str, val)) if isinstance(val, list) else str(val)
            parts.append(
                text if key == "value" else f"{key if key.isalpha() else key + '-step'} {text}"
            )
    unit = f" {v['unit']}" if "unit" in v else ""
    return "; ".join(parts) + unit


def _section_physics(doc, groups, cells):
    doc.h2(SECTIONS[9])
    presets = sorted({g.physics for g in groups})
    if len(presets) < 2:
        which = presets[0] if presets else "none"
        doc.p(
            f"Only the `{which}` preset ran, so there is no comparison of physics presets "
            '(a sweep with physics = ["realistic", "ussr2008"] has one).'
        )
        return
    a, b = presets[:2]
    doc.p(f"The same robots and strategies under `{a}` and `{b}`: window velocity, convergence.")
    rows = []
    robots = sorted({g.robot for g in groups}, key=_robot_key)
    for robot in robots:
        ga = next((g for g in groups if g.robot == robot and g.physics == a), None)
        gb = next((g for g in groups if g.robot == robot and g.physics == b), None)
        if ga is None or gb is None:
            rows.append([robot, "-", f"only under {a if ga else b}", "", "", "", "", ""])
            continue
        ma, mb = _main(ga, cells), _main(gb, cells)
        for s in STRATEGY_ORDER:
            if s not in ma or s not in mb:
                continue
            va = np.array([ga.trials[r]["velocity"] for r in ma[s]])
            vb = np.array([gb.trials[r]["velocity"] for r in mb[s]])
            ca = [ga.trials[r]["convergence_time_s"] for r in ma[s] if ga.trials[r]["converged"]]
            cb = [gb.trials[r]["convergence_time_s"] for r in mb[s] if gb.trials[r]["converged"]]
            p = (
                an.welch(va, vb)[2]
                if va.size > 1 and vb.size > 1 and np.ptp(np.r_[va, vb]) > 0
                else float("nan")
            )
            rows.append(
                [
                    robot,
                    s,
                    f"{_f(va.mean())} ± {_f(_mean_sd(va)[1])}",
                    f"{_f(vb.mean())} ± {_f(_mean_sd(vb)[1])}",
                    _p(p),
                    f"{len(ca)}/{va.size}" + (f", {np.mean(ca):.0f} s" if ca else ""),
                    f"{len(cb)}/{vb.size}" + (f", {np.mean(cb):.0f} s" if cb else ""),
                    f"{_f(ga.land.best[1])} / {_f(gb.land.best[1])}"
                    if ga.land and gb.land
                    else "-",
                ]
            )
    doc.table(
        [
            "robot",
            "strategy",
            f"velocity {a} (m/s)",
            f"velocity {b} (m/s)",
            "Welch P",
            f"converged {a}, mean",
            f"converged {b}, mean",
            f"best landscape {a} / {b}",
        ],
        rows,
    )


__all__ = [
    "SECTIONS",
    "GroundTruth",
    "ReportError",
    "landscape_paths",
    "load_paper_numbers",
    "read_landscape_cache",
    "write_landscape_cache",
    "write_report",
]
