"""The report's words: the glossary, the disagreement sentence, the replay against its record."""

import numpy as np
import pandas as pd
import pytest

from forecast import StateScale
from markovtest import as_panel
from policy import EvaluationResults
from policy.offline.explain import GLOSSARY, disagreements, replay_against_record
from policy.offline.replay import ReplayTrace


def trace(states, actions, modelled=None):
    s = np.asarray(states, float)
    a = np.column_stack([np.asarray(actions, np.int8), np.full(len(s), -1, np.int8)])
    m = np.zeros(s.shape, bool) if modelled is None else np.asarray(modelled, bool)
    return ReplayTrace(s, a, np.full(len(s), -1), m, 1)


SETTINGS = {"deviation": "fill", "budget": 1, "runs": 1, "seed": 0}


def results(whittle_acts, record=None, modelled=None):
    # 2 arms, 3 steps, start 1, threshold 0.5; arm 1 is critical. TARI keeps both engaged
    # (4 engaged arm-steps), Whittle one arm one step (1), control none.
    traces = {"TARI": [trace([[1, .6, .6], [1, .6, .6]], [[0, 1], [0, 0]], modelled)],
              "Whittle": [trace([[1, .6, .4], [1, .4, .4]], whittle_acts, modelled)],
              "control": [trace([[1, .4, .4], [1, .4, .4]], [[0, 0], [0, 0]], modelled)]}
    return EvaluationResults(traces, 0.5, StateScale(0, 120), np.array([False, True]),
                             np.arange(2), np.arange(3), dict(SETTINGS), record=record)


def test_the_report_has_a_glossary_line_per_term(tmp_path):
    text = results([[0, 1], [0, 0]]).write(tmp_path, state_unit="secs", n_boot=20)
    glossary = text.split("Glossary:\n", 1)[1].splitlines()
    assert [line.split(":")[0] for line in glossary] == [f"- {t}" for t, _ in GLOSSARY]
    for term in ("engaged arm-steps", "off the record", "deviated", "critical arms reached",
                 "drops prevented"):
        assert any(term in line for line in glossary), term
    assert "in secs, summed over arms and steps" in text.split("Glossary:")[1]
    assert (tmp_path / "report.md").read_text() == text


def test_no_disagreement_sentence_when_every_metric_favours_one_policy():
    # Whittle acts on arm 0, TARI's arm: TARI leads on every count, ties on critical (0 %)
    text = results([[0, 1], [0, 0]]).summary(state_unit="secs", n_boot=20)
    assert "disagree" not in text


def test_the_disagreement_sentence_names_both_sides_with_the_numbers():
    # Whittle calls arm 1, the critical one: TARI leads on the counts (4 - 1 = 3 engaged
    # arm-steps, 288 - 216 = 72 secs, shares 100 % and 25 %, drops prevented 4 and 1), Whittle
    # on critical arms reached (100 % against 0 %); TARI and control do not disagree
    text = results([[0, 0], [0, 1]]).summary(state_unit="secs", n_boot=20)
    lines = [line for line in text.splitlines() if "disagree" in line]
    assert lines == [
        "TARI and Whittle disagree: TARI leads on engaged arm-steps (+3.00) and share engaged "
        "of the arms in the replay (+75.0 points) and total secs (+72.0) and drops prevented "
        "(+3.0) but Whittle on critical arms reached (+100.0 points): TARI keeps more arms "
        "engaged and keeps a larger share of its replayed arms engaged and adds more secs in "
        "total and has fewer arm-steps below the threshold among the arms still replayed, "
        "while Whittle reaches more of the arms at high dropout risk."]
    assert "Critical arms: 1; reached by the end (%): TARI 0.0, Whittle 100.0, control 0.0" \
        in text


def test_disagreements_ignore_ties_and_missing_values():
    lead = pd.DataFrame({"a": [0.0, np.nan, 2.0], "b": [-1.0, -2.0, 0.0]},
                        index=["engagement", "critical", "duration"])
    assert disagreements(lead) == []
    lead.loc["critical", "a"] = -5.0
    out = disagreements(lead, deviation="exit")
    assert len(out) == 1 and out[0].startswith("TARI and a disagree: TARI leads on total "
                                               "state units (+2.0) but a on critical arms "
                                               "reached (+5.0 points)")
    assert "under exit an arm that has left the replay counts neither" in out[0]


def test_the_report_compares_the_replay_with_its_record():
    # the record: engaged at 3 of its 4 replayed arm-steps, called at 2 of 4 decisions; every
    # replayed state is the model's (all below 0.5 but TARI's arm-steps at 0.6)
    rec = as_panel([[1, .9, .9], [1, .9, .3]], actions=[[1, 0, 0], [0, 1, 0]])
    every = np.ones((2, 3), bool)
    text = results([[0, 1], [0, 0]], record=rec, modelled=every).summary(n_boot=20)
    assert "Replayed states from the model (%): TARI 100.0, Whittle 100.0, control 100.0" \
        in text
    assert ("The record over the same steps: 75.0 % of the observed arm-steps engaged; "
            "calls at 50.0 % of the recorded decisions, where the budget allows 50.0 %") in text
    # TARI's replay is 100 % engaged: not far below the record, so no warning
    assert "far less engaged" not in text


def test_a_replay_far_below_its_record_is_flagged_with_the_model_s_numbers():
    out = replay_against_record({"TARI": 0.2, "control": 0.1}, 47.5,
                                {"TARI": 99.3, "control": 99.4}, 0.034, 104.9, 100.0,
                                "jbsteps30")
    assert out == [
        "The replay is far less engaged than the record (TARI 0.2 % against 47.5 % of the "
        "recorded arm-steps): 99 % of the replayed states are the counterfactual model's "
        "forecasts, expected values of which only 0.034 % reach the threshold 100 jbsteps30 "
        "(the largest is 104.9 jbsteps30), so the engagement metrics here say more about the "
        "model than about the policies."]
    assert replay_against_record({"TARI": 30.0}, 47.5, {"TARI": 99.0}, 1.0, 120.0, 100.0,
                                 "s") == []


@pytest.mark.parametrize("untreated, said", [(True, True), (False, False)])
def test_no_critical_arm_because_every_arm_was_called_is_said(untreated, said):
    rec = as_panel([[1, .9, .9], [1, .9, .3]], actions=[[1, 0, 0], [0, 1, 0]])
    res = results([[0, 1], [0, 0]], record=rec)
    res = EvaluationResults(res.traces, 0.5, res.scale, np.array([False, False]), res.arms,
                            res.times, {**SETTINGS, "critical_untreated": untreated},
                            record=rec)
    text = res.summary(n_boot=20)
    assert ("Critical arms: none in the test arms (every test arm was called in the record"
            in text) is said
