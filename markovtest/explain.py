"""Plain words for an order selection: what the sample kept, what the columns mean, the fitted
chains of the chosen orders, the sparse tables and gaps, and a verdict that reconciles the
criteria.

:meth:`markovtest.OrderSelectionResults.summary` prints them; the command line's JSON output
carries the same facts and verdict.
"""

from __future__ import annotations

import dataclasses
import textwrap
from typing import Any

import numpy as np

from .counts import Encoded, TransitionCounts, target_cells
from .nested import COCHRAN_SHARE

__all__ = ["WORDINGS", "SampleFacts", "Wording", "legend", "notes", "probability_blocks",
           "sample_facts", "verdict", "wrap"]

#: Largest number of observed contexts whose transition probabilities the summary prints.
MAX_PRINTED_CONTEXTS = 16
#: Targets a context below which the in-sample criteria of an order are flagged.
FEW_TARGETS = 5.0


@dataclasses.dataclass(frozen=True)
class Wording:
    """The advice of an order selection's notes and verdict, as its reader acts on it: in
    Python (:meth:`~markovtest.OrderSelectionResults.summary`) or from the ``markovtest``
    command (``WORDINGS`` holds both).

    Attributes
    ----------
    further : str
        How to test orders above the largest one fitted, ``{top}``.
    fewer : str
        How to keep more transitions in the common sample.
    chain : str
        Where to read the fitted chain of order ``{h}`` when it is too large to print.

    Examples
    --------
    >>> from markovtest.explain import WORDINGS
    >>> WORDINGS["markovtest"].further.format(top=3)
    'run again with --max-order above 3'
    """

    further: str
    fewer: str
    chain: str


#: The wordings of the Python reader and of the ``markovtest`` command.
WORDINGS = {
    "python": Wording(further="call select_order again with max_order above {top}",
                      fewer="a lower max_order keeps more",
                      chain="fit_chain(data, order={h}).params"),
    "markovtest": Wording(further="run again with --max-order above {top}",
                          fewer="a lower --max-order keeps more",
                          chain="run again with --format json"),
}


@dataclasses.dataclass(frozen=True)
class SampleFacts:
    """What the data held and what the common sample of an order selection kept.

    Attributes
    ----------
    n_arms : int
        Arms in the data.
    n_observed : int
        Observed states.
    n_transitions : int
        Pairs of observed states at consecutive times: every transition in the data.
    n_targets : int
        Transitions scored by every order (the common sample).
    n_gaps : int
        Missing observations between an arm's first and last observed state.
    n_gap_arms : int
        Arms with at least one such gap.
    n_idle_arms : int
        Arms with no target in the common sample (too short, or broken by gaps).

    Examples
    --------
    >>> from markovtest import select_order
    >>> res = select_order([[0, 1, None, 1, 0, 0, 1], [1, 1]], max_order=1)
    >>> f = res.facts
    >>> f.n_transitions, f.n_targets, f.n_gaps, f.n_idle_arms
    (5, 5, 1, 0)
    """

    n_arms: int
    n_observed: int
    n_transitions: int
    n_targets: int
    n_gaps: int
    n_gap_arms: int
    n_idle_arms: int


def sample_facts(enc: Encoded, top: TransitionCounts, start: int) -> SampleFacts:
    """The :class:`SampleFacts` of encoded data and the counts of the highest order.

    Examples
    --------
    >>> from markovtest.counts import count, encode
    >>> from markovtest.explain import sample_facts
    >>> enc = encode([[0, 1, None, 1, 0, 0, 1], [1, 1]])
    >>> f = sample_facts(enc, count(enc, 2, 2), 2)
    >>> f.n_observed, f.n_transitions, f.n_targets, f.n_gaps, f.n_idle_arms
    (8, 5, 2, 1, 1)
    """
    seen = enc.codes >= 0
    n_seen = seen.sum(axis=1)
    first = np.argmax(seen, axis=1)
    last = seen.shape[1] - 1 - np.argmax(seen[:, ::-1], axis=1)
    gaps = np.where(n_seen > 0, last - first + 1 - n_seen, 0)
    _, arms = target_cells(enc, top.order, start)
    return SampleFacts(
        n_arms=enc.n_arms, n_observed=int(n_seen.sum()),
        n_transitions=int((seen[:, 1:] & seen[:, :-1]).sum()), n_targets=top.n_targets,
        n_gaps=int(gaps.sum()), n_gap_arms=int((gaps > 0).sum()),
        n_idle_arms=enc.n_arms - len(np.unique(arms)))


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def wrap(text: str, width: int = 100, indent: str = "  ", first: str = "") -> list[str]:
    """``text`` in lines of at most ``width`` characters, continuation lines indented."""
    return textwrap.wrap(text, width=width, initial_indent=first, subsequent_indent=indent,
                         break_on_hyphens=False)


def _p(value: float) -> str:
    """``p = 0.0123`` or ``p < 0.0001``, as the summary tables print p-values."""
    return "p < 0.0001" if value < 1e-4 else f"p = {value:.4f}"


def kept_line(facts: SampleFacts, start: int) -> str:
    """The sentence on how many transitions the common sample keeps, and why."""
    why = (f"a target is scored only when the {start} states before it are observed, so "
           "every order is scored on the same targets" if start else "every transition is a "
           "target")
    return (f"kept: {facts.n_targets} of the {facts.n_transitions} observed transitions; "
            f"{why}")


def notes(res: Any, wording: Wording = WORDINGS["python"]) -> list[str]:
    """Sentences on the sample and the tables a reader should know about (empty when none).

    The common sample when it drops transitions, the gaps in the series, arms that enter no
    row, and the orders whose tables are sparse or fitted from few targets a context.

    Parameters
    ----------
    res : OrderSelectionResults
    wording : Wording, default=WORDINGS["python"]
        The reader's advice (how to keep more transitions).

    Returns
    -------
    list of str

    Examples
    --------
    >>> from markovtest import select_order
    >>> from markovtest.explain import notes
    >>> res = select_order([[0, 1, None, 1, 0, 0, 1, 1, 0], [1, 1]], max_order=2)
    >>> for sentence in notes(res):
    ...     print(sentence[:75])
    kept: 4 of the 7 observed transitions; a target is scored only when the 2 s
    gaps: 1 missing observation inside the series of 1 arm; no transition spans
    1 arm has no target in the common sample (fewer than 3 consecutive observed
    sparse tables: at orders 1, 2 more than 20 % of the expected counts are bel
    few targets: orders 1, 2 fit their contexts from fewer than 5 targets each
    """
    f, t, start = res.facts, res.table, res.start
    lines: list[str] = []
    if f.n_targets < f.n_transitions:
        lines.append(kept_line(f, start) + (f" ({wording.fewer})" if start else ""))
    if f.n_gaps:
        after = (f"; no transition spans a gap, and after one the next {start} states are "
                 "context only" if start else "; no transition spans a gap")
        lines.append(f"gaps: {_plural(f.n_gaps, 'missing observation')} inside the series "
                       f"of {_plural(f.n_gap_arms, 'arm')}{after}")
    if f.n_idle_arms:
        verb = "has" if f.n_idle_arms == 1 else "have"
        lines.append(f"{_plural(f.n_idle_arms, 'arm')} {verb} no target in the common sample "
                       f"(fewer than {start + 1} consecutive observed states)")
    sparse = [h for h in t.index[1:] if t.loc[h, "small_expected"] > COCHRAN_SHARE]
    if sparse:
        mc = [str(h) for h in sparse if t.loc[h, "method"] == "conditional"]
        how = (f"; the tests at {'order' if len(mc) == 1 else 'orders'} {', '.join(mc)} used "
               "the conditional Monte-Carlo test, valid on sparse tables" if mc else
               "; their asymptotic p-values are unreliable")
        share = f"{100 * COCHRAN_SHARE:.0f} %"
        lines.append(f"sparse tables: at {'order' if len(sparse) == 1 else 'orders'} "
                     f"{', '.join(map(str, sparse))} more than {share} of the expected counts "
                     f"are below 5 (E<5 %){how}")
    per = f.n_targets / t["n_contexts"].clip(lower=1)
    few = [int(h) for h in t.index[1:] if per[h] < FEW_TARGETS]
    if few:
        h = few[-1]
        lines.append(
            f"few targets: {'order' if len(few) == 1 else 'orders'} "
            f"{', '.join(map(str, few))} fit their contexts from fewer than {FEW_TARGETS:g} "
            f"targets each ({f.n_targets} targets, {t.loc[h, 'n_contexts']} contexts at order "
            f"{h}): their AIC, BIC and in-sample NLL overfit; read the tests and the held-out "
            "columns")
    return lines


def legend(res: Any) -> list[str]:
    """The lines under the summary's tables that say what each column means.

    Examples
    --------
    >>> from markovtest import select_order
    >>> from markovtest.explain import legend
    >>> print(legend(select_order([0, 0, 1, 1] * 10, max_order=2))[0])
    columns: contexts = observed contexts (past states, with the action if any); params = free
    """
    h = res.counts.order
    fit = ("columns: contexts = observed contexts (past states, with the action if any); "
           f"params = free parameters ({res.parameters}: "
           + ("k-1 per possible context" if res.parameters == "full" else
              "k-1 per observed context" if res.parameters == "observed" else
              "non-zero probabilities minus contexts")
           + "); llf = log-likelihood of the common sample; AIC = -2 llf + 2 params, BIC = "
           "-2 llf + params log(targets), smaller is better; rel NLL % = in-sample improvement "
           "of the negative log-likelihood over order 1")
    if res.cv:
        fit += (f"; cv llf, cv NLL/obs, cv rel % = the same on arms held out ({res.cv}-fold "
                "by arm); cv SE = standard error of the best order's cv llf minus this "
                "order's, paired over arms, in log-likelihood units like cv llf (0 at the "
                "best order)")
    tests = ("tests: row h tests H0 'order h-1' against H1 'order h'; G2 (likelihood ratio) "
             "and X2 (Pearson) with their df and asymptotic p-values p(G2), p(X2); E<5 % = "
             "share of expected counts below 5 (above 20 % the asymptotic p-values are "
             "unreliable); method, p = the test used and its p-value; p vs max = H0 'order h' "
             f"against H1 'order {h}', the p-value the test criterion reads")
    return wrap(fit) + wrap(tests)


def probability_blocks(res: Any, wording: Wording = WORDINGS["python"]) -> list[str]:
    """The fitted transition probabilities of each order a criterion chose, with the labels.

    An order with more than ``MAX_PRINTED_CONTEXTS`` observed contexts is named, not printed,
    with where to read it.

    Parameters
    ----------
    res : OrderSelectionResults
    wording : Wording, default=WORDINGS["python"]
        The reader's way to the chain that is not printed.

    Returns
    -------
    list of str

    Examples
    --------
    >>> from markovtest import select_order
    >>> from markovtest.explain import probability_blocks
    >>> res = select_order(["lo", "lo", "hi", "hi"] * 10, max_order=2)
    >>> print("\\n".join(probability_blocks(res)))
    transition probabilities at order 2 (chosen by aic, bic, test), states hi, lo:
    s[t+1]       hi   lo
    s[t-1] s[t]
    hi     hi    0.0  1.0
           lo    0.0  1.0
    lo     hi    1.0  0.0
           lo    1.0  0.0
    """
    by_order: dict[int, list[str]] = {}
    for name, h in res.selected.items():
        by_order.setdefault(int(h), []).append(name)
    labels = ", ".join(map(str, res.counts.labels))
    lines = []
    for h, names in sorted(by_order.items()):
        c = res.counts.marginalize(h)
        head = f"transition probabilities at order {h} (chosen by {', '.join(names)})"
        if len(c.contexts) > MAX_PRINTED_CONTEXTS:
            lines += wrap(f"{head}: {len(c.contexts)} contexts, not printed: "
                           f"{wording.chain.format(h=h)}")
            continue
        lines += [f"{head}, states {labels}:", c.probabilities.round(3).to_string()]
    return lines


def _meaning(h: int, actions: bool) -> str:
    given = ", given the action" if actions else ""
    if h == 0:
        return f"the next state does not depend on the past states{given}"
    if h == 1:
        return (f"a first-order Markov chain: the next state depends on the current state "
                f"only{given}")
    return f"the next state depends on the last {h} states{given}: not first-order Markov"


def verdict(res: Any, further: str = WORDINGS["python"].further) -> str:
    """One or two sentences that reconcile the criteria of an order selection.

    The test criterion answers "is there dependence beyond order h?" (the Markov question);
    the held-out likelihood (or BIC without cross-validation) answers "which order predicts
    best?". Where they differ, the verdict says what the difference means and which order to
    use for which purpose.

    Parameters
    ----------
    res : OrderSelectionResults
    further : str, default=WORDINGS["python"].further
        How the reader tests higher orders when the test rejects every order below the
        largest, ``{top}`` standing for it: ``WORDINGS`` holds the Python and
        ``markovtest`` wordings; a program that fixes the largest order (``tari demo``)
        names its own way.

    Returns
    -------
    str

    Examples
    --------
    >>> from markovtest import select_order
    >>> from markovtest.explain import verdict
    >>> from markovtest.explain import wrap
    >>> print("\\n".join(wrap(verdict(select_order([0, 0, 1, 1] * 10, max_order=2)), 80)))
    verdict: every criterion chooses order 2: the next state depends on the last 2
      states: not first-order Markov.
    """
    sel = res.selected
    acts = res.counts.action_context != "none"
    if len(set(sel.values())) == 1:
        return f"verdict: every criterion chooses order {sel['test']}: " \
               f"{_meaning(sel['test'], acts)}."
    t, top = sel["test"], res.counts.order
    pred_name = "cv" if "cv" in sel else "bic"
    p = sel[pred_name]
    if t == 0 and top == 0:
        markov = "the test has nothing to compare"
    elif t == top:
        pv = res.table.loc[top - 1, "p_vs_max"]
        markov = (f"the test rejects every order below {top} (order {top - 1} against {top}: "
                  f"{_p(pv)}, level {res.test_level:.3g}): the dependence may reach beyond "
                  f"order {top}; {further.format(top=top)}")
    else:
        pv = res.table.loc[t, "p_vs_max"]
        markov = (f"the test keeps order {t} (order {t} against {top}: {_p(pv)}, above "
                  f"the level {res.test_level:.3g}"
                  + (f"; order {t - 1} is rejected, "
                     f"{_p(res.table.loc[t - 1, 'p_vs_max'])}" if t else "")
                  + f"): {_meaning(t, acts)}")
    who = ("the held-out likelihood (cv) of new arms" if pred_name == "cv" else
           "BIC, which charges log(targets) a parameter,")
    if p < t:
        why = ("too weak, or too particular to these arms, to help predict new arms"
               if pred_name == "cv" else "too weak to pay for its parameters at this sample size")
        pred = f"{who} chooses order {p}: the extra dependence is real in these data but {why}"
    elif p > t:
        pred = (f"{who} chooses order {p}: a higher order predicts better although the test "
                f"does not reject order {t} at its level; the extra dependence is weak")
    else:
        pred = f"{who} agrees"
    text = f"verdict: {markov}. For prediction, {pred}."
    if p != t:
        text += (f" Use order {t} to judge the Markov assumption and order {p} as the model "
                 "that predicts or plans.")
    others = {k: v for k, v in sel.items() if k not in ("test", pred_name) and v not in (t, p)}
    if others:
        text += " " + "; ".join(
            f"{k.upper()}'s {v} " + ("is in-sample with a light penalty and overfits sparse "
                                     "tables" if k == "aic" else "is a third reading")
            for k, v in others.items()) + "."
    return text
