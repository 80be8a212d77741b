"""`mjx-atron export`: a sweep folder as one tidy table, read back by pandas (CSV and Parquet)."""

import numpy as np
import pandas as pd
from cli_helpers import assert_usage_error, cli_inline
from test_report import make_sweep

from mjx_atron.analysis.export import COLUMNS, tidy_rows
from mjx_atron.analysis.stats import controller_codes
from mjx_atron.sim.morphology import parse_morphology
from mjx_atron.study.results import load_run


def test_the_table_has_a_row_per_trial_and_window_with_every_parameter(tmp_path):
    sweep_dir, _ = make_sweep(tmp_path)
    sweep = load_run(sweep_dir)
    rows = tidy_rows(sweep_dir, window_min=1.0)
    n_trials = sum(len(run.trials) for run in sweep.runs.values())
    some = next(iter(sweep.runs.values()))
    per = int(round(60.0 / some.period_s))
    windows = -(-some.reward.shape[1] // per)
    assert len(rows) == n_trials * windows
    df = pd.DataFrame(rows)
    assert list(df.columns) == COLUMNS
    # one trial's windows, computed here from its arrays
    group, run = next(iter(sweep.runs.items()))
    active = parse_morphology(run.meta["config"]["morphology"]).active
    letters = controller_codes(run.q, active, letters=True)
    mine = df[(df.group == group) & (df.trial == run.trials[1]["index"])
              & (df.cell == run.trials[1]["cell"])]  # fmt: skip
    for _, r in mine.iterrows():
        a, b = r.window * per, min(run.reward.shape[1], (r.window + 1) * per)
        np.testing.assert_allclose(
            r.velocity, np.mean(run.reward[1, a:b]) / run.period_s, rtol=1e-6
        )  # (float32 arrays)
        assert r.controller == letters[1, b - 1] and r.periods == b - a
        assert r.strategy == run.trials[1]["strategy"] and r.alpha == run.trials[1]["alpha"]


def test_csv_and_parquet_round_trip_through_pandas(tmp_path):
    sweep_dir, _ = make_sweep(tmp_path)
    csv, parquet = tmp_path / "t.csv", tmp_path / "t.parquet"
    for out in (csv, parquet):
        r = cli_inline("export", sweep_dir, "--out", out, "--window-min", "2")
        assert r.returncode == 0, r.stderr
    a, b = pd.read_csv(csv, keep_default_na=False), pd.read_parquet(parquet)
    assert len(a) == len(b) > 0 and list(a.columns) == list(b.columns) == COLUMNS
    np.testing.assert_allclose(a.velocity.to_numpy(float), b.velocity.to_numpy(float))
    assert (a.controller.astype(str) == b.controller.astype(str)).all()
    r = cli_inline(
        "export", sweep_dir, "--out", tmp_path / "u.csv"
    )  # the default: 1-minute windows
    n = len(tidy_rows(sweep_dir, 1.0))
    assert n > len(a) and r.stdout.strip() == f"wrote {tmp_path / 'u.csv'}: {n} rows", r.stdout
    assert_usage_error(cli_inline("export", sweep_dir, "--out", csv), "already exists")
    assert_usage_error(
        cli_inline("export", sweep_dir, "--out", tmp_path / "t.xlsx"), ".csv or .parquet"
    )
