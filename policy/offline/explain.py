"""The words of an evaluation report: what each metric means, where the metrics disagree,
and how far the replay is from the record it started from."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

__all__ = ["GLOSSARY", "METHOD_NAMES", "disagreements", "glossary", "pct",
           "replay_against_record", "share"]

#: Each deviation rule by name, with the paper's number.
METHOD_NAMES = {"fill": "counterfactual fill (the paper's Method 1)",
                "exit": "exit at the first deviation (the paper's Method 2)"}

#: One line per term of the report, in the report's order (``{state}``: the state's unit).
GLOSSARY = (
    ("engaged", "an arm whose state is at or above the threshold at a step"),
    ("engaged arm-steps", "one engaged arm at one step counts 1, summed over arms and steps "
                          "(a step is one value of the time column: a week in the paper)"),
    ("mean weekly engagement improvement", "the step-by-step difference in engaged arms, "
                                           "averaged over the steps"),
    ("relative (%)", "that difference over the other policy's engaged arms, averaged over "
                     "the steps where it has any (mean relative) or summed first "
                     "(relative inc. cumulative)"),
    ("cumulative additional duration", "the difference in the states themselves, in "
                                       "{state}, summed over arms and steps"),
    ("share engaged of the arms in the replay", "engaged arms over the arms still replayed "
                                                "at that step, averaged over the steps"),
    ("drops prevented", "arm-steps below the threshold under control minus under the "
                        "policy, among the arms still replayed, summed to the end"),
    ("critical arms reached", "of the arms the record shows at high dropout risk (engaged "
                              "early on, not engaged at each of the last steps, by default "
                              "never called), the share the policy called at least once"),
    ("off the record (deviated)", "an arm whose replay once took another action than its "
                                  "record; from then on its states are the counterfactual "
                                  "model's forecasts (fill), or it has left the replay (exit)"),
    ("from the model", "replayed states that are the counterfactual model's forecasts (after "
                       "a deviation, or filling a gap) rather than recorded ones"),
)


def glossary(state_unit: str = "state units") -> list[str]:
    """The report's glossary, one ``- term: meaning`` line per term.

    Examples
    --------
    >>> from policy.offline.explain import glossary
    >>> print(glossary("secs")[4])
    - cumulative additional duration: the difference in the states themselves, in secs,
    summed over arms and steps
    """
    return [f"- {term}: {text.format(state=state_unit)}" for term, text in GLOSSARY]


#: What leading on each compared quantity means, for the disagreement sentence.
_MEANS = {
    "engagement": "keeps more arms engaged",
    "share": "keeps a larger share of its replayed arms engaged",
    "duration": "adds more {state} in total",
    "drops": "has fewer arm-steps below the threshold among the arms still replayed",
    "critical": "reaches more of the arms at high dropout risk",
}


def disagreements(lead: pd.DataFrame, reference: str = "TARI",
                  state_unit: str = "state units", deviation: str = "fill") -> list[str]:
    """One sentence per policy whose comparison with ``reference`` goes both ways.

    Parameters
    ----------
    lead : pandas.DataFrame
        One column per other policy; rows among ``engagement`` (cumulative additional
        engaged arm-steps, reference minus other), ``share`` (mean share engaged of the
        arms in the replay, in points), ``duration`` (the same in the state's units),
        ``drops`` (drops prevented by the end, reference minus other) and
        ``critical`` (critical arms reached by the end, %, reference minus other). A
        positive value favours ``reference``; zero or NaN favours neither.
    reference : str, default="TARI"
    state_unit : str, default="state units"
    deviation : {"fill", "exit"}, default="fill"
        Under ``"exit"`` a sentence about drops says that arms which left stop counting.

    Returns
    -------
    list of str
        Empty when every metric favours the same policy (or none).

    Examples
    --------
    >>> import pandas as pd
    >>> from policy.offline.explain import disagreements
    >>> lead = pd.DataFrame({"Whittle": [4.4, -10.0], "random": [1.6, 5.0]},
    ...                     index=["engagement", "critical"])
    >>> for line in disagreements(lead):
    ...     print(line)
    TARI and Whittle disagree: TARI leads on engaged arm-steps (+4.40) but Whittle on
    critical arms reached (+10.0 points): TARI keeps more arms engaged, while Whittle
    reaches more of the arms at high dropout risk.
    """
    label = {"engagement": ("engaged arm-steps", "{:+.2f}"),
             "share": ("share engaged of the arms in the replay", "{:+.1f} points"),
             "duration": (f"total {state_unit}", "{:+.1f}"),
             "drops": ("drops prevented", "{:+.1f}"),
             "critical": ("critical arms reached", "{:+.1f} points")}
    out = []
    for name in lead.columns:
        col = lead[name].dropna()
        ours, theirs = col[col > 0], col[col < 0]
        if ours.empty or theirs.empty:
            continue

        def said(values: pd.Series, sign: float) -> str:
            return " and ".join(f"{label[k][0]} ({label[k][1].format(sign * v)})"
                                for k, v in values.items())

        def means(values: pd.Series) -> str:
            return " and ".join(_MEANS[k].format(state=state_unit) for k in values.index)

        text = (f"{reference} and {name} disagree: {reference} leads on {said(ours, 1)} but "
                f"{name} on {said(theirs, -1)}: {reference} {means(ours)}, while {name} "
                f"{means(theirs)}")
        if deviation == "exit":
            text += (" (under exit an arm that has left the replay counts neither as engaged "
                     "nor as a drop, so a policy that departs from the record more often has "
                     "fewer of both: the share engaged is the fairer comparison)")
        out.append(text + ".")
    return out


def replay_against_record(engaged: Mapping[str, float], recorded: float,
                          from_model: Mapping[str, float], model_engaged: float,
                          largest: float, threshold: float, state_unit: str) -> list[str]:
    """A warning when the replay is far less engaged than the record it started from.

    Parameters
    ----------
    engaged : mapping of str to float
        Per policy, the share (%) engaged of the arm-steps replayed.
    recorded : float
        The share (%) engaged of the recorded arm-steps over the same steps.
    from_model : mapping of str to float
        Per policy, the share (%) of replayed states that are the model's forecasts.
    model_engaged : float
        The share (%) of the model's forecasts at or above the threshold (all policies).
    largest : float
        The largest of the model's forecasts, in the state's units.
    threshold : float
        The threshold, in the state's units.
    state_unit : str

    Returns
    -------
    list of str
        One sentence when every policy's engagement is under half the record's, else
        none.

    Examples
    --------
    >>> from policy.offline.explain import replay_against_record
    >>> for line in replay_against_record({"TARI": 0.2, "control": 0.2}, 29.4,
    ...                                   {"TARI": 98.0, "control": 97.0}, 0.1, 95.0,
    ...                                   100.0, "steps"):
    ...     print(line)
    The replay is far less engaged than the record (TARI 0.2 % against 29.4 % of the
    recorded arm-steps): 97 to 98 % of the replayed states are the counterfactual model's
    forecasts, expected values of which only 0.1 % reach the threshold 100 steps (the
    largest is 95 steps), so the engagement metrics here say more about the model than
    about the policies.
    """
    if not engaged or not recorded > 0 or max(engaged.values()) >= recorded / 2:
        return []
    ref = next(iter(engaged))
    lo, hi = min(from_model.values()), max(from_model.values())
    share = f"{lo:.0f}" if round(lo) == round(hi) else f"{lo:.0f} to {hi:.0f}"
    return [f"The replay is far less engaged than the record ({ref} {pct(engaged[ref])} % "
            f"against {recorded:.1f} % of the recorded arm-steps): {share} % of the replayed "
            f"states are the counterfactual model's forecasts, expected values of which only "
            f"{pct(model_engaged)} % reach the threshold {threshold:g} {state_unit} (the "
            f"largest is {largest:.4g} {state_unit}), so the engagement metrics here say "
            "more about the model than about the policies."]


def pct(value: float) -> str:
    """A percentage as the report prints it: one decimal, two significant digits below 1.

    Examples
    --------
    >>> from policy.offline.explain import pct
    >>> pct(29.44), pct(0.034), pct(0.0)
    ('29.4', '0.034', '0.0')
    """
    return f"{value:.2g}" if 0 < abs(value) < 1 else f"{value:.1f}"


def share(mask: np.ndarray, within: np.ndarray) -> float:
    """``mask``'s share (%) of the cells where ``within`` holds (NaN if none).

    Examples
    --------
    >>> import numpy as np
    >>> from policy.offline.explain import share
    >>> share(np.array([True, False, True]), np.array([True, True, False]))
    50.0
    """
    n = int(within.sum())
    return float((mask & within).sum() / n * 100) if n else float("nan")
