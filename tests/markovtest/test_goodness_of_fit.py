"""gof_test against a brute-force twin, the exact multinomial law, and its error messages.

The brute-force twin (``brute.goodness_of_fit``) loops over the transitions of every
trajectory at any order, with gaps and actions; the R comparison is in
``test_r_stationarity.py``.
"""

import itertools
import math
import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings

from markovtest import SparseTableWarning, fit_chain, gof_test

from . import brute
from .strategies import panels


def _random_chain(rng, k, order, mode):
    """{context tuple: {next: p}} over every context, some probabilities zero."""
    states = [list(range(k))] * order
    acts = {"none": [], "current": [[0, 1]], "history": [[0, 1]] * order}[mode]
    chain = {}
    for ctx in itertools.product(*states, *acts):
        p = rng.dirichlet(np.ones(k))
        chain[ctx] = dict(enumerate(p))
    return chain


def _frame(chain, k, order, mode):
    names = [f"s[t-{j}]" if j else "s[t]" for j in range(order - 1, -1, -1)]
    if mode == "current":
        names.append("a[t]")
    if mode == "history":
        names += [f"a[t-{j}]" if j else "a[t]" for j in range(order - 1, -1, -1)]
    rows = [[chain[c][j] for j in range(k)] for c in chain]
    index = (pd.MultiIndex.from_tuples(list(chain), names=names) if len(names) > 1 else
             pd.Index([c[0] for c in chain], name=names[0]) if names else
             pd.Index(["(none)"], name="context"))
    return pd.DataFrame(rows, index=index, columns=pd.Index(range(k), name="s[t+1]"))


@settings(max_examples=60, deadline=None)
@given(panels(max_arms=4, max_len=20, max_k=3))
def test_equals_brute_force_with_gaps_and_actions(data):
    seqs, acts = data
    k = 1 + max(s for x in seqs for s in x if s is not None)
    rng = np.random.default_rng(len(seqs))
    for order, mode in ((0, "none"), (1, "current"), (2, "history"), (1, "none")):
        chain = _random_chain(rng, k, order, mode)
        g2, x2, df = brute.goodness_of_fit(seqs, acts, chain, order, mode)
        frame = _frame(chain, k, order, mode)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SparseTableWarning)
                res = gof_test(seqs, frame, actions=acts, method="g2")
                pearson = gof_test(seqs, frame, actions=acts, method="pearson")
        except ValueError as exc:
            assert "no targets" in str(exc)
            continue
        assert res.order == order and res.action_context == mode
        assert res.statistic == pytest.approx(g2, abs=1e-9)
        assert pearson.statistic == pytest.approx(x2, abs=1e-9)
        assert res.df == df
        assert res.contexts["statistic"].sum() == pytest.approx(g2, abs=1e-9)


@pytest.mark.filterwarnings("ignore::markovtest.SparseTableWarning")
def test_array_and_fitted_chain_forms_agree_with_the_frame():
    rng = np.random.default_rng(0)
    seqs = rng.integers(0, 3, size=(20, 15))
    acts = rng.integers(0, 2, size=(20, 15))
    other = fit_chain(rng.integers(0, 3, size=(30, 15)), order=2,
                      actions=rng.integers(0, 2, size=(30, 15)))
    by_fit = gof_test(seqs, other, actions=acts, method="g2")
    by_frame = gof_test(seqs, other.params, actions=acts, method="g2")
    by_array = gof_test(seqs, other.params.to_numpy(), actions=acts, method="g2")
    assert by_fit.order == by_array.order == 2
    assert by_fit.statistic == by_frame.statistic == pytest.approx(by_array.statistic)
    assert by_fit.df == by_array.df == 18 * 2    # 3^2 contexts x 2 actions, 3 states


def test_montecarlo_matches_the_exact_multinomial_law():
    x = [0, 0, 1, 0, 1, 1, 1, 0, 0]
    p = np.array([[0.6, 0.4], [0.2, 0.8]])
    res = gof_test(x, p, method="montecarlo", n_boot=20_000, random_state=3)
    n = {0: [2, 2], 1: [2, 2]}    # from 0: 0->0 twice, 0->1 twice; from 1: the same

    def g2(c, counts):
        e = sum(counts) * p[c]
        return 2 * sum(o * math.log(o / ei) for o, ei in zip(counts, e, strict=True) if o)

    t_obs = g2(0, n[0]) + g2(1, n[1])
    assert res.statistic == pytest.approx(t_obs)
    laws = []
    for c in (0, 1):
        m = sum(n[c])
        laws.append([(math.comb(m, j) * p[c][0] ** j * p[c][1] ** (m - j),
                      g2(c, [j, m - j])) for j in range(m + 1)])
    exact = sum(pa * pb for (pa, a), (pb, b) in itertools.product(*laws)
                if a + b >= t_obs - 1e-9)
    assert res.pvalue == pytest.approx(exact, abs=3 * math.sqrt(exact * (1 - exact) / 20_000))


def test_auto_and_sparse_warning():
    assert gof_test([0, 1, 0, 0, 1, 1, 0, 1], [[0.7, 0.3], [0.3, 0.7]]).method == "montecarlo"
    dense = np.random.default_rng(0).integers(0, 2, size=2000)
    assert gof_test(dense, [[0.5, 0.5], [0.5, 0.5]]).method == "g2"
    with pytest.warns(SparseTableWarning, match="goodness-of-fit test"):
        gof_test([0, 1, 0, 0, 1, 1, 0, 1], [[0.7, 0.3], [0.3, 0.7]], method="g2")


def test_summary_frame_and_contexts():
    res = gof_test([0, 1, 1, 0, 1, 0, 0, 1] * 10, [[0.25, 0.75], [0.75, 0.25]])
    assert "given order-1 chain" in res.summary()
    assert list(res.to_frame().columns[:3]) == ["statistic", "pvalue", "df"]
    assert res.contexts.index.tolist() == ["(0)", "(1)"]
    assert res.contexts["n"].sum() == res.nobs == 79
    x2 = gof_test([0, 1, 1, 0, 1, 0, 0, 1] * 10, [[0.25, 0.75], [0.75, 0.25]],
                  method="montecarlo", statistic="pearson", n_boot=19)
    assert x2.statistic_name == "pearson" and "\nX2: " in x2.summary()


@pytest.mark.parametrize(("data", "chain", "kwargs", "match"), [
    ([0, 1, 1, 0], [[1.0, 0.0], [0.5, 0.5]], {}, r"the data show the transition \(0\) -> 1 "
     r"\(1 times\) that the chain gives probability 0"),
    ([0, 1, 2, 0], [[0.5, 0.5], [0.5, 0.5]], {}, "state 2 of the data is not a state of the "
     "chain"),
    ([0, 1, 1, 0], [[0.5, 0.5]] * 3, {}, r"a chain array of order h has k\^h \(k=2 states\) "
     "rows; got 3"),
    ([0, 1, 1, 0], [[0.5, 0.5]] * 2, {"order": 2}, "a chain array of order 2"),
    ([0, 1, 1, 0], [[0.5, 0.6], [0.5, 0.5]], {}, r"the chain's row for context \(0\) is not a "
     "probability distribution"),
    ([0, 1, 1, 0], [[0.5, 0.5], [0.5, 0.5]], {"method": "bootstrap"}, "method must be one of"),
])
def test_errors_name_what_is_wrong(data, chain, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gof_test(data, chain, **kwargs)


def test_errors_of_frames():
    fitted = fit_chain([[0, 0, 1, 1]], order=2)
    with pytest.raises(ValueError, match=r"the data have context \(1, 1\) \(s\[t-1\], s\[t\]\) "
                       "that the chain does not have"):
        gof_test([1, 1, 0], fitted)
    with pytest.raises(ValueError, match="order=1 but the chain is of order 2"):
        gof_test([0, 1, 1, 1], fitted, order=1)
    with_actions = fit_chain([[0, 1, 1, 0]], actions=[[1, 0, 1, 0]], order=1)
    with pytest.raises(ValueError, match=r"the chain's contexts hold actions \(current "
                       "action\\); the data have none"):
        gof_test([0, 1, 1, 0], with_actions)
    bad = pd.DataFrame([[0.5, 0.5]], index=pd.Index([0], name="x"))
    with pytest.raises(ValueError, match="context columns must be named"):
        gof_test([0, 1], bad)
