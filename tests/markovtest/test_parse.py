"""The readers' rules for categorical states (markovtest.parse): a rare label is named."""

import subprocess
import sys
import warnings
from collections import Counter

import numpy as np
import pandas as pd
import pytest

from markovtest import Panel, as_panel
from markovtest.exceptions import RareLabelWarning
from markovtest.parse import rare_labels


def levels(n_arms=80, n_steps=48, seed=0):
    rng = np.random.default_rng(seed)
    return pd.DataFrame({"id": np.repeat([f"a{i:02d}" for i in range(n_arms)], n_steps),
                         "week": np.tile(np.arange(n_steps), n_arms),
                         "level": rng.choice(["low", "mid", "high"], n_arms * n_steps)})


def read(df, **kw):
    return Panel.from_frame(df, arm="id", time="week", state="level", **kw)


def quiet(df, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RareLabelWarning)
        return read(df, **kw)


def test_a_misspelt_label_is_named_with_where_it_is_and_the_label_meant():
    df = levels()
    df.loc[1234, "level"] = "lwo"
    arm, week = df.id[1234], df.week[1234]
    with pytest.warns(RareLabelWarning) as caught:
        p = read(df)
    assert str(caught[0].message) == (
        f"state column 'level': state 'lwo' is seen 1 time among 3,840 observed states (arm "
        f"'{arm}', week={week}); did you mean 'low'? Every distinct label is a state of its own")
    assert len(caught) == 1 and p.categories == ("high", "low", "lwo", "mid")  # nothing fixed


def test_rare_labels_without_a_close_one_and_more_than_three_are_counted():
    df = levels()
    df.loc[[5, 6], "level"] = "N/A"
    df.loc[[100, 900, 2000], "level"] = ["hgih", "mdi", "zzz"]
    with pytest.warns(RareLabelWarning) as caught:
        read(df)
    assert str(caught[0].message) == (
        "state column 'level': state 'N/A' is seen 2 times among 3,840 observed states (arm "
        "'a00', week=5); state 'hgih' is seen 1 time among 3,840 observed states (arm 'a02', "
        "week=4); did you mean 'high'?; state 'mdi' is seen 1 time among 3,840 observed "
        "states (arm 'a18', week=36); did you mean 'mid'?; 1 more state is as rare; every "
        "distinct label is a state of its own")


def brute_rare(values):
    """The rule by hand: words seen <= 3 times and in < 0.5 % of values, a common one beside."""
    seen = Counter(values)
    rare = {v for v, n in seen.items() if n <= 3 and n < 0.005 * len(values)}

    def word(v):
        try:
            float(v)
        except ValueError:
            return True
        return False

    return set() if rare == set(seen) else {v for v in rare if word(v)}


@pytest.mark.parametrize(("n_common", "rare"), [
    (200, {"lwo": 1}),          # 1 of 201: under 0.5 %
    (199, {"lwo": 1}),          # 1 of 200: 0.5 %, not under
    (600, {"lwo": 3}),          # 3 of 603
    (2000, {"lwo": 4}),         # 4 times: more than 3
    (2000, {"5": 1}),           # a number written as text: a code, not a misspelling
    (2000, {"lwo": 1, "x": 2}),
    (0, {f"w{i}": 1 for i in range(300)}),   # every label rare: nothing stands out
])
def test_the_rule_agrees_with_counting_by_hand(n_common, rare):
    values = ["low"] * n_common + [v for v, n in rare.items() for _ in range(n)]
    values = np.random.default_rng(1).permutation(values).tolist()
    df = pd.DataFrame({"id": 0, "week": range(len(values)), "level": values})
    expected = brute_rare(values)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RareLabelWarning)
        read(df, state_type="categorical")
    named = {v for w in caught for v in expected | set(rare) if f"state {v!r} is" in
             str(w.message)}
    assert named == expected and len(caught) == (1 if expected else 0)


def test_every_reader_of_labels_warns_and_numbers_as_labels_do_not():
    arms = [["low", "mid", "high"] * 70 + ["hihg"]]
    with pytest.warns(RareLabelWarning, match=r"^states: state 'hihg' is seen 1 time among "
                      r"211 observed states; did you mean 'high'\?"):
        as_panel(arms)
    df = levels().assign(level=lambda d: d.level.map({"low": 0, "mid": 1, "high": 2}))
    df.loc[[7, 8], "level"] = 9
    assert quiet(df, state_type="categorical").categories == (0, 1, 2, 9)
    assert quiet(levels()).categories == ("high", "low", "mid")


def test_rare_labels_names_nothing_when_no_label_is_rare():
    codes = np.repeat([0, 1], 300)
    assert rare_labels(["low", "high"], codes, np.arange(600), (600,)) is None


def test_the_markovtest_command_prints_the_warning_and_runs(tmp_path):
    df = levels()
    df.to_csv(tmp_path / "clean.csv", index=False)
    df.loc[1234, "level"] = "lwo"
    df.to_csv(tmp_path / "typo.csv", index=False)
    args = ["--arm", "id", "--time", "week", "--state", "level", "--max-order", "1"]
    outs = {name: subprocess.run([sys.executable, "-m", "markovtest.cli",
                                  str(tmp_path / f"{name}.csv"), *args],
                                 capture_output=True, text=True)
            for name in ("clean", "typo")}      # a user's run: Python's own warning filters
    assert [o.returncode for o in outs.values()] == [0, 0]
    assert outs["clean"].stderr == ""
    err = outs["typo"].stderr
    assert (f"RareLabelWarning: state column 'level': state 'lwo' is seen 1 time among 3,840 "
            f"observed states (arm '{df.id[1234]}', week={df.week[1234]}); did you mean "
            "'low'?") in err, err
    assert "4 states" in outs["typo"].stdout and "3 states" in outs["clean"].stdout
