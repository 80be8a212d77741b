"""Section 1 of the report: the sweep's setup, groups and cells, where it ran and for how long."""

from __future__ import annotations

import tomllib
from pathlib import Path

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.groups import strategy_order
from mjx_atron.analysis.report.numbers import fmt_num

TITLE = "1. Setup"


def _packed_with(pack: dict | None, name: str) -> str:
    """The other groups a group shared its worlds with (sweep --pack), or "-" (alone)."""
    if not pack:
        return "-"
    return ", ".join(m for m in pack.get("members", []) if m != name) or "-"


def _fmt_q(q) -> str:
    if not q:
        return "initial phase (each action once)"
    if isinstance(q, str):
        return f"[{q.replace(' ', ', ')}]"
    return "[" + ", ".join(f"{v:g}" for v in q) + "]"


def setup_section(ctx: ReportContext) -> Section:
    """The sweep's settings, environment and timing; a table of its groups and one of its cells."""
    doc = Section(TITLE)
    sweep, groups, cells, man = ctx.sweep, ctx.groups, ctx.cells, ctx.manifest
    desc = ""
    toml = Path(sweep.path) / "sweep.toml"
    if toml.is_file():
        try:
            desc = tomllib.loads(toml.read_text()).get("description", "")
        except (tomllib.TOMLDecodeError, OSError):
            desc = ""
    n_trials = sum(len(g.trials) for g in groups)
    physics = sorted({c["physics"] for c in cells})
    strategies = sorted({c["strategy"] for c in cells}, key=strategy_order)
    env = man.get("environment") or next(
        (g.run.meta.get("environment") for g in groups if g.run.meta.get("environment")), {}
    )
    rows = [
        ["sweep" if (Path(sweep.path) / "sweep.json").is_file() else "run",
         f"`{man.get('name', '?')}`"
         + (f": {desc}" if desc else "")],  # fmt: skip
        ["status", str(man.get("status", "?"))],
        [
            "trials",
            f"{n_trials} recorded of {man.get('n_trials', '?')} planned, in {len(cells)} cells "
            f"and {len(man.get('groups', {}))} (robot, physics) groups",
        ],
        [
            "trial length",
            f"{man.get('minutes', '?')} min = {man.get('n_periods', '?')} periods of "
            f"{man.get('period_s', '?')} s ({fmt_num(man.get('trial_hours'), 1)} trial-hours)",
        ],
        ["seed", str(man.get("seed", "?"))],
        ["physics presets", ", ".join(physics)],
        ["engine", _engine_text(man, groups)],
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
                fmt_num(timing.get("compile_s", info.get("compile_s")), 0),
                fmt_num(timing.get("steps_per_s"), 0, thousands=True),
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
    for m in ctx.missing:
        doc.note(m)
    return doc


def _calls_wall(calls: list[dict]) -> float:
    """The wall time of a run.json's or sweep.json's "calls", summed."""
    return sum(float(c.get("wall_s") or 0.0) for c in calls)


def _engine_text(man: dict, groups) -> str:
    """The physics engine of the sweep (or its runs: folders from before the switch are jax)."""
    engines = {man.get("engine")} if man.get("engine") else {
        str((g.run.meta.get("config") or {}).get("engine", "jax")) for g in groups
    }
    text = ", ".join(sorted(engines)) or "jax"
    if "warp" in engines:
        text += " (MuJoCo Warp: reruns agree in statistics, not bit for bit)"
    return text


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
    return fmt_num(last_wall, 0) + (f" (last of {len(resumes) + 1} calls)" if resumes else "")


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
