"""The plain words of an order selection: sample facts, notes, legend, chains and verdict."""

import json

import numpy as np
import pandas as pd
import pytest

from markovtest import fit_chain, select_order
from markovtest.cli import main
from markovtest.explain import WORDINGS, notes, probability_blocks, verdict


def _panel_with_gaps(seed: int, n_arms: int = 12) -> list[list[float]]:
    rng = np.random.default_rng(seed)
    arms = []
    for _ in range(n_arms):
        x = rng.integers(0, 3, size=int(rng.integers(2, 15))).astype(float)
        x[rng.random(x.size) < 0.15] = np.nan
        arms.append(x.tolist())
    return arms


def _brute_facts(arms: list[list[float]], order: int) -> dict[str, int]:
    """Loop twin of SampleFacts: every quantity counted position by position."""
    transitions = targets = gaps = gap_arms = idle = 0
    for x in arms:
        seen = [not np.isnan(v) for v in x]
        idx = [i for i, s in enumerate(seen) if s]
        inside = (idx[-1] - idx[0] + 1 - len(idx)) if idx else 0
        gaps += inside
        gap_arms += inside > 0
        transitions += sum(seen[i] and seen[i + 1] for i in range(len(x) - 1))
        mine = sum(all(seen[i - order:i + 1]) for i in range(order, len(x)))
        targets += mine
        idle += mine == 0
    return {"n_transitions": transitions, "n_targets": targets, "n_gaps": gaps,
            "n_gap_arms": gap_arms, "n_idle_arms": idle}


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("order", [1, 2, 3])
def test_sample_facts_match_a_loop_over_positions(seed, order):
    arms = _panel_with_gaps(seed)
    f = select_order(arms, max_order=order).facts
    got = {k: getattr(f, k) for k in _brute_facts(arms, order)}
    assert got == _brute_facts(arms, order)
    assert f.n_observed == sum(int(np.sum(~np.isnan(x))) for x in arms)


def test_notes_name_what_was_dropped_only_when_something_was():
    dense = select_order([[0, 1, 1, 0, 1, 0, 0, 1] * 20], max_order=1)
    assert not any(n.startswith(("gaps", "kept")) for n in notes(dense))
    gappy = select_order([[0, 1, None, 1, 0, 0, 1, 1, 0] * 10, [1, 1]], max_order=2)
    text = " ".join(notes(gappy))
    assert "gaps: 10 missing observations inside the series of 1 arm" in text
    assert f"kept: {gappy.nobs} of the {gappy.facts.n_transitions} observed" in text
    assert "1 arm has no target" in text


def test_sparse_tables_are_named_even_when_auto_chose_a_valid_test():
    rng = np.random.default_rng(1)
    res = select_order(rng.integers(0, 3, size=(30, 6)), max_order=3, random_state=0)
    assert res.warnings == []   # "auto" used the conditional test: nothing to warn of
    sparse = [n for n in notes(res) if n.startswith("sparse tables")]
    assert sparse and "conditional Monte-Carlo" in sparse[0]
    assert any(n.startswith("few targets") for n in notes(res))


def test_probabilities_of_each_chosen_order_are_the_common_sample_chain():
    rng = np.random.default_rng(2)
    x = rng.choice(["lo", "mid", "hi"], size=(8, 40)).tolist()
    res = select_order(x, max_order=2)
    text = "\n".join(probability_blocks(res))
    for h in set(res.selected.values()):
        chain = fit_chain(x, order=h, start=2).params.round(3)
        assert chain.to_string() in text
    assert "states hi, lo, mid" in text


def _order2(n: int, seed: int, flip: float) -> list[int]:
    rng = np.random.default_rng(seed)
    x = [0, 1]
    for _ in range(n):
        x.append(x[-2] if rng.random() > flip else 1 - x[-2])
    return x


def test_verdict_when_the_criteria_agree_and_when_they_split():
    agree = select_order(_order2(3000, 0, 0.1), max_order=3)
    assert verdict(agree).startswith("verdict: every criterion chooses order 2")
    split = select_order(_order2(400, 3, 0.42), max_order=4, random_state=0)
    sel = split.selected
    if sel["test"] == sel["bic"]:
        pytest.skip("this sample does not split the criteria")
    text = verdict(split)
    assert f"the test keeps order {sel['test']}" in text
    assert f"chooses order {sel['bic']}" in text
    assert f"Use order {sel['test']} to judge the Markov assumption" in text


def test_verdict_says_how_to_test_higher_orders_where_it_is_read(tmp_path, capsys):
    """Every order below the largest rejected, BIC for order 0: the advice to look beyond
    order 2 names select_order's max_order in Python and --max-order on the command line."""
    x = _order2(3000, 0, 0.46)
    res = select_order(x, max_order=2)
    assert res.selected == {"aic": 2, "bic": 0, "test": 2}
    python = ("the dependence may reach beyond order 2; call select_order again with max_order "
              "above 2. For prediction")
    assert python in verdict(res) and python in " ".join(res.summary().split())
    assert "the dependence may reach beyond order 2; do this. For" in verdict(res, "do this")
    pd.DataFrame({"arm": 0, "t": range(len(x)), "s": x}).to_csv(tmp_path / "x.csv", index=False)
    args = [str(tmp_path / "x.csv"), "--arm", "arm", "--time", "t", "--state", "s",
            "--max-order", "2"]
    command = "the dependence may reach beyond order 2; run again with --max-order above 2. For"
    assert main(args) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert command in out and "max_order" not in out.split("verdict:")[1]
    assert main([*args, "--format", "json"]) == 0
    assert command in json.loads(capsys.readouterr().out)["verdict"]


def test_summary_has_legend_probabilities_and_verdict():
    text = select_order([_order2(200, s, 0.1) for s in range(6)], max_order=3, cv=3).summary()
    assert "tests: row h tests H0 'order h-1' against H1 'order h'" in text
    assert "cv SE = standard error" in text and "log-likelihood units" in text
    assert "transition probabilities at order 2" in text
    assert "\nverdict: " in text
    assert max(len(line) for line in text.splitlines()) <= 100


def test_json_carries_the_sample_the_verdict_and_the_chains(capsys, tmp_path):
    csv = tmp_path / "d.csv"
    rows = ["id,week,level"]
    for a, x in enumerate(_panel_with_gaps(4, 20)):
        rows += [f"a{a},{t},{['lo', 'mid', 'hi'][int(v)]}" for t, v in enumerate(x)
                 if not np.isnan(v)]
    csv.write_text("\n".join(rows) + "\n")
    assert main([str(csv), "--arm", "id", "--time", "week", "--state", "level",
                 "--max-order", "1", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["verdict"].startswith("verdict: ")
    assert doc["sample"]["n_gaps"] > 0
    chain = doc["chains"][str(doc["selected"]["test"])]
    assert all(abs(sum(v for k, v in r.items() if k.startswith("p(")) - 1) < 1e-9
               for r in chain)


def test_advice_is_worded_for_where_it_is_read(tmp_path, capsys):
    """The note on the transitions the common sample drops and the name of a chain too large
    to print: Python's names in ``summary()``, the command's options on the command line
    (text and JSON), and no Python name in the command's output."""
    rng = np.random.default_rng(7)
    arms = []
    for _ in range(30):         # 5 states, order 2 (25 contexts), with gaps
        x = list(rng.integers(0, 5, 2))
        for _ in range(60):
            x.append((x[-1] + 2 * x[-2]) % 5 if rng.random() < 0.9 else int(rng.integers(5)))
        arms.append([float(v) if rng.random() > 0.05 else np.nan for v in x])
    res = select_order(arms, max_order=2)
    assert res.selected["test"] == 2 and len(res.counts.contexts) > 16
    text = " ".join(res.summary().split())
    assert "(a lower max_order keeps more)" in text
    assert "not printed: fit_chain(data, order=2).params" in text
    assert " ".join(res.summary("markovtest").split()) == " ".join(
        res.summary(WORDINGS["markovtest"]).split())
    for bad in ("R", 3, None):
        with pytest.raises(ValueError, match="wording must be one of 'python', 'markovtest'"):
            res.summary(bad)
    rows = [{"id": a, "week": t, "s": int(v)} for a, x in enumerate(arms)
            for t, v in enumerate(x) if not np.isnan(v)]
    pd.DataFrame(rows).to_csv(tmp_path / "x.csv", index=False)
    args = [str(tmp_path / "x.csv"), "--arm", "id", "--time", "week", "--state", "s",
            "--max-order", "2"]
    assert main(args) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "(a lower --max-order keeps more)" in out
    assert "not printed: run again with --format json" in out
    for name in ("max_order", "fit_chain", "select_order", ".params"):
        assert name not in out, name
    assert main([*args, "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert any("(a lower --max-order keeps more)" in n for n in doc["notes"])
    assert "max_order" not in " ".join(doc["notes"]) + doc["verdict"]
