"""tari rank block by block (policy.deploy.stream) against the whole file read into one panel."""

import re

import numpy as np
import pandas as pd
import pytest

from forecast import ARXForecaster, StateScale
from policy import Columns, Deployment, rank_arms
from policy.cli import main
from policy.deploy.deployment import read_panel, save_deployment
from policy.deploy.stream import _arms_bar, _complete_arms, index_file, rank_file

from ..programme import history_frame

COLS = Columns("id", "week", "secs", "called")
DEP = Deployment(COLS, StateScale(0, 120), 30.0)


@pytest.fixture(scope="module")
def model():
    return ARXForecaster(history=3).fit(read_panel(history_frame(60, 14, seed=1), COLS,
                                                   DEP.scale))


@pytest.fixture(scope="module")
def frame():
    df = history_frame(n_arms=40, n_steps=9, seed=5)
    df = df[~((df.id == "m003") & (df.week < 7))]  # too short to rank: a skipped arm
    return df.reset_index(drop=True)


def whole(model, df, budget=5, **kw):
    return rank_arms(model, DEP.read(df), budget, 0.25, 12, random_state=3, **kw)


def assert_same(a, b):
    pd.testing.assert_frame_equal(a.calls, b.calls)
    pd.testing.assert_frame_equal(a.skipped, b.skipped)
    assert (a.budget, a.n_arms) == (b.budget, b.n_arms)


@pytest.mark.parametrize("order", ["by arm", "by time", "shuffled"])
@pytest.mark.parametrize("block_rows", [1, 4, 9, 10, 100, 10_000])
@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_any_cut_and_any_row_order_gives_the_whole_file_result(model, frame, tmp_path, order,
                                                               block_rows, fmt):
    """Boundaries inside arms, arms scattered over the file: the same list, not re-sorted."""
    df = {"by arm": frame, "by time": frame.sort_values(["week", "id"]),
          "shuffled": frame.sample(frac=1, random_state=0)}[order].reset_index(drop=True)
    path = tmp_path / f"now.{fmt}"
    df.to_csv(path, index=False) if fmt == "csv" else df.to_parquet(path, row_group_size=7)
    ref = whole(model, pd.read_csv(path) if fmt == "csv" else pd.read_parquet(path))
    assert_same(rank_file(path, model, DEP, 5, 0.25, 12, random_state=3,
                          block_rows=block_rows), ref)


def test_blocks_hold_whole_arms_and_only_continuing_arms_wait(frame, tmp_path):
    frame.to_csv(tmp_path / "now.csv", index=False)
    ix = index_file(tmp_path / "now.csv", DEP, 10)
    blocks = list(_complete_arms(tmp_path / "now.csv", DEP, ix, 10))
    arms = [set(b.id) for b in blocks]
    assert all(not (a & b) for i, a in enumerate(arms) for b in arms[i + 1:])
    assert sum(map(len, blocks)) == len(frame)
    assert max(map(len, blocks)) <= 10 + 9  # a block plus the rest of one arm


def test_threads_do_not_change_the_result(model, frame, tmp_path):
    frame.to_parquet(tmp_path / "now.parquet")
    one = rank_file(tmp_path / "now.parquet", model, DEP, 5, 0.25, 12, block_rows=20,
                    n_threads=1)
    assert_same(rank_file(tmp_path / "now.parquet", model, DEP, 5, 0.25, 12, block_rows=20,
                          n_threads=3), one)


def test_a_directory_of_files_cut_inside_arms(model, frame, tmp_path):
    (tmp_path / "parts").mkdir()
    for j, rows in enumerate(np.array_split(np.arange(len(frame)), 4)):
        frame.iloc[rows].to_parquet(tmp_path / "parts" / f"p{j}.parquet", row_group_size=5)
    assert_same(rank_file(tmp_path / "parts", model, DEP, 0.1, 0.25, 12, random_state=3,
                          block_rows=8), whole(model, frame, budget=0.1))


def test_duplicates_across_blocks_are_an_error_naming_the_file_rows(model, frame, tmp_path,
                                                                    capsys):
    df = pd.concat([frame, frame.iloc[[2]]], ignore_index=True)
    df.to_csv(tmp_path / "dup.csv", index=False)
    with pytest.raises(ValueError, match=r"id='m000', week=2 appears 2 times: rows 3, "
                                         f"{len(df)} of the data \\(lines 4, {len(df) + 1} of "
                                         r"a CSV file, its header being line 1\)$"):
        rank_file(tmp_path / "dup.csv", model, DEP, 2, 0.25, 12, block_rows=5)
    lines = (tmp_path / "dup.csv").read_text().splitlines()   # the lines the message names
    assert lines[4 - 1] == lines[len(df) + 1 - 1] and lines[4 - 1].startswith("m000,2,")
    out = tmp_path / "c.csv"
    save_deployment(model, DEP, tmp_path / "m.skops")
    code = main(["rank", str(tmp_path / "dup.csv"), "--model", str(tmp_path / "m.skops"),
                 "--budget", "2", "--block-rows", "5", "--output", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "duplicate (arm, time) rows" in err
    assert not out.exists()


def test_a_missing_arm_late_in_the_file_is_named_by_its_row(model, frame, tmp_path):
    df = frame.copy()
    df.loc[200, "id"] = None
    df.to_csv(tmp_path / "gap.csv", index=False)
    with pytest.raises(ValueError, match=r"column 'id' has a missing value at row 201 of "
                       r"the data \(line 202 of a CSV file"):
        rank_file(tmp_path / "gap.csv", model, DEP, 2, 0.25, 12, block_rows=16)


def test_csv_chunks_that_read_a_column_differently_are_read_as_the_whole_file(model, frame,
                                                                              tmp_path):
    df = frame.copy()
    df["id"] = df.id.str[1:]  # numbers ...
    df.loc[df.id == "039", "id"] = "x39"  # ... and, in the last chunk only, text
    df.to_csv(tmp_path / "mixed.csv", index=False)
    ref = whole(model, pd.read_csv(tmp_path / "mixed.csv"))
    # the whole file reads every id as text (object on pandas 2, str on pandas 3)
    assert pd.api.types.is_string_dtype(ref.calls.arm)
    assert ref.calls.arm.map(type).eq(str).all()
    assert_same(rank_file(tmp_path / "mixed.csv", model, DEP, 5, 0.25, 12, random_state=3,
                          block_rows=50), ref)


def test_the_budget_error_is_the_whole_file_one(model, frame, tmp_path):
    frame.to_csv(tmp_path / "now.csv", index=False)
    with pytest.raises(ValueError) as whole_err:
        whole(model, frame, budget=40, max_age=0)
    with pytest.raises(ValueError) as block_err:
        rank_file(tmp_path / "now.csv", model, DEP, 40, 0.25, 12, max_age=0, block_rows=7)
    assert str(block_err.value) == str(whole_err.value)


@pytest.mark.parametrize("bad, message", [(0, "positive integer"), (True, "positive integer")])
def test_block_rows_must_be_positive(model, frame, tmp_path, bad, message):
    frame.to_csv(tmp_path / "now.csv", index=False)
    with pytest.raises(ValueError, match=message):
        rank_file(tmp_path / "now.csv", model, DEP, 2, 0.25, block_rows=bad)


def test_a_part_off_the_files_time_grid_is_refused():
    from markovtest import Panel
    from policy.deploy.stream import on_grid

    with pytest.raises(ValueError, match="'time' mixes numbers and text"):
        on_grid(Panel([[0.5]], times=np.array(["w1"], dtype=object)), np.arange(3))


def test_a_bad_time_late_in_the_file_is_named_by_its_row(model, frame, tmp_path):
    df = frame.astype({"week": object})
    df.loc[250, "week"] = "w5"
    df.to_csv(tmp_path / "t.csv", index=False)
    arm = df.id[250]
    with pytest.raises(ValueError, match=rf"arm '{arm}' has 'w5' at row 251 of the data "
                       r"\(line 252 of a CSV file"):
        rank_file(tmp_path / "t.csv", model, DEP, 2, 0.25, 12, block_rows=16)


@pytest.mark.parametrize("typos", [[250], [3, 250, 351], [3, 80, 250, 351]])
@pytest.mark.parametrize("block_rows", [16, 10_000])
def test_a_typo_in_a_state_is_counted_over_the_whole_file(model, frame, tmp_path, typos,
                                                          block_rows):
    """Whatever the blocks, the message of the whole file read at once: every value counted,
    the first three typos in file order, before any block is scored."""
    df = frame.astype({"secs": object})
    df.loc[typos, "secs"] = [f"{i}O" for i in range(len(typos))]
    df.to_csv(tmp_path / "t.csv", index=False)
    with pytest.raises(ValueError) as whole:
        DEP.read(pd.read_csv(tmp_path / "t.csv"))
    first = ", ".join(f"'{i}O' (arm '{df.id[r]}', week={df.week[r]})"
                      for i, r in enumerate(typos[:3]))
    assert str(whole.value) == (
        f"state column 'secs' must be numeric: {len(typos)} of {df.secs.notna().sum()} values "
        f"{'is' if len(typos) == 1 else 'are'} text, {first}{', ...' if len(typos) > 3 else ''}"
        "; fix these values")
    with pytest.raises(ValueError) as blocks:
        rank_file(tmp_path / "t.csv", model, DEP, 2, 0.25, 12, block_rows=block_rows)
    assert str(blocks.value) == str(whole.value)


@pytest.mark.parametrize(("total", "step", "counts"), [
    (61, 20, ["0/61 arms", "20/61 arms", "40/61 arms", "60/61 arms", "61/61 arms"]),
    (1_000_000, 250_000, ["0/1,000,000 arms", "250,000/1,000,000 arms",
                          "500,000/1,000,000 arms", "750,000/1,000,000 arms",
                          "1,000,000/1,000,000 arms"]),
])
def test_the_progress_bar_shows_whole_arms_at_any_size(capsys, total, step, counts):
    """Never "61.0/61.0" or "20.0/61.0": arms are whole; a million stays legible."""
    bar = _arms_bar(total, True)
    bar.mininterval = bar.miniters = 0          # draw on every update
    while bar.n < total:
        bar.update(min(step, total - bar.n))
    bar.close()
    states = capsys.readouterr().err.rstrip("\n").split("\r")
    shown = [re.search(r"\| (\S+ arms) \[", s).group(1) for s in states if s]
    assert list(dict.fromkeys(shown)) == counts, states     # close() draws the last again
    assert states[-1].startswith("scoring: 100%") and "arms/s]" in states[-1], states


def test_the_progress_bar_counts_the_arms_and_no_progress_leaves_stderr_empty(model, frame,
                                                                               tmp_path, capsys):
    frame.to_csv(tmp_path / "now.csv", index=False)
    save_deployment(model, DEP, tmp_path / "m.skops")
    n_arms = frame.id.nunique()
    errs = []
    for name, flags in (("bar", []), ("quiet", ["--no-progress"])):
        code = main(["rank", str(tmp_path / "now.csv"), "--model", str(tmp_path / "m.skops"),
                     "--budget", "2", "--block-rows", "50", "--output",
                     str(tmp_path / f"{name}.csv"), *flags])
        assert code == 0
        errs.append(capsys.readouterr().err)
    bar, quiet = errs
    assert quiet == ""
    # the bar's last state: every arm scored, counted whole, with a rate
    last = bar.rstrip("\n").split("\r")[-1]
    assert last.startswith("scoring: 100%") and f"| {n_arms}/{n_arms} arms [" in last, bar
    assert "arms/s" in last and bar.endswith("\n") and bar.count("\n") == 1, bar
    assert (tmp_path / "bar.csv").read_bytes() == (tmp_path / "quiet.csv").read_bytes()


@pytest.mark.parametrize("span", [3, 40, 10**6])     # dense cells (counted) and sparse (sorted)
def test_check_duplicates_agrees_with_pandas(span):
    from policy.deploy.stream import _check_duplicates

    rng = np.random.default_rng(span)
    for trial in range(60):
        n = int(rng.integers(1, 40))
        codes = rng.integers(5, 5 + int(rng.integers(1, 12)), n)
        times = rng.integers(-3, -3 + span, n)
        if trial % 3 == 0:      # an (arm, time) pair made to repeat
            j = int(rng.integers(n))
            codes, times = np.append(codes, codes[j]), np.append(times, times[j])
        df = pd.DataFrame({"arm": codes.astype(str), "time": times, "_code": codes,
                           "_row": np.arange(len(codes))})
        if df.duplicated(["arm", "time"]).any():
            with pytest.raises(ValueError, match="duplicate"):
                _check_duplicates(df, "arm", "time")
        else:
            _check_duplicates(df, "arm", "time")
