"""homogeneity_test against R markovchain 0.11.1 verifyHomogeneity and a brute-force twin.

``reference/homogeneity_reference.csv`` and ``reference/homogeneity_sales.csv`` were written
by ``reference/homogeneity_reference.R`` (R 4.2, Debian r-cran-markovchain 0.9.1 for the
``sales`` data, markovchain 0.11.1's verifyHomogeneity, methods "G" and "Pearson"; the
command is in that script's header). R covers order 1 without actions; the brute-force twin
(``brute.homogeneity``) covers higher orders, gaps and actions.
"""

import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings

from markovtest import Panel, SparseTableWarning, discretize, homogeneity_test
from markovtest.datasets import load_heartsteps

from . import brute
from .strategies import panels

HERE = Path(__file__).parent / "reference"
REF = pd.read_csv(HERE / "homogeneity_reference.csv")


def _case(name):
    if name == "sales":
        df = pd.read_csv(HERE / "homogeneity_sales.csv", dtype={"x": str})
        return Panel.from_frame(df, arm="arm", time="time", state="x"), None
    panel = discretize(load_heartsteps(), threshold=100)
    if name == "heartsteps_users":
        return panel, None
    return panel, np.asarray(panel.arms) % 3


@pytest.mark.parametrize("row", REF.to_dict("records"), ids=lambda r: f"{r['case']}-{r['method']}")
def test_equals_r_markovchain_verifyhomogeneity(row):
    panel, groups = _case(row["case"])
    method = "g2" if row["method"] == "G" else "pearson"
    with warnings.catch_warnings():     # R computes on sparse tables too; compare anyway
        warnings.simplefilter("ignore", SparseTableWarning)
        res = homogeneity_test(panel, order=1, groups=groups, method=method,
                               action_context="none")
    assert res.n_groups == row["groups"]
    assert res.statistic == pytest.approx(row["statistic"], rel=1e-10)
    assert res.df == row["dof"]
    assert res.pvalue == pytest.approx(row["p_value"], rel=1e-8)


@settings(max_examples=60, deadline=None)
@given(panels(max_arms=5, max_len=20, max_k=3))
def test_equals_brute_force_with_gaps_and_actions(data):
    seqs, acts = data
    groups = [i % 2 for i in range(len(seqs))]
    for order, mode in ((0, "none"), (1, "current"), (2, "history")):
        g2, x2, df = brute.homogeneity(seqs, acts, groups, order, mode)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SparseTableWarning)
                res = homogeneity_test(seqs, order=order, groups=groups, actions=acts,
                                       action_context=mode)
                pearson = homogeneity_test(seqs, order=order, groups=groups, actions=acts,
                                           action_context=mode, method="pearson")
        except ValueError as exc:   # fewer than two groups with targets, or none at all
            assert "nothing to compare" in str(exc) or "no targets" in str(exc)
            continue
        assert res.statistic == pytest.approx(g2, abs=1e-9)
        assert res.df == df
        assert pearson.statistic == pytest.approx(x2, abs=1e-9)


def _two_kinds(stay_b, n_arms=40, length=30, seed=0):
    rng = np.random.default_rng(seed)
    arms = []
    for i in range(n_arms):
        stay = 0.8 if i % 2 == 0 else stay_b
        x = [int(rng.integers(2))]
        for _ in range(length - 1):
            x.append(x[-1] if rng.random() < stay else 1 - x[-1])
        arms.append(x)
    return arms, [i % 2 for i in range(n_arms)]


def test_monte_carlo_methods_reject_different_chains_and_are_seeded():
    arms, groups = _two_kinds(0.3)
    for method, g in (("permutation", groups), ("bootstrap", groups), ("bootstrap", None)):
        res = homogeneity_test(arms, groups=g, method=method, n_boot=99, random_state=3)
        assert res.pvalue == 0.01
        assert res.n_boot == 99 and len(res.boot_statistics) == 99
    a = homogeneity_test(arms, groups=groups, method="permutation", n_boot=50, random_state=4)
    b = homogeneity_test(arms, groups=groups, method="permutation", n_boot=50, random_state=4)
    assert np.array_equal(a.boot_statistics, b.boot_statistics)


def test_permutation_of_one_chain_does_not_reject():
    arms, groups = _two_kinds(0.8)      # both groups the same chain
    res = homogeneity_test(arms, groups=groups, method="permutation", n_boot=199,
                           random_state=0)
    assert res.pvalue > 0.05
    # the permuted statistics are the statistic of the relabelled panel
    perm = np.random.default_rng(0).permutation(np.asarray(groups))
    assert res.boot_statistics[0] == pytest.approx(
        homogeneity_test(arms, groups=perm).statistic)


def test_sparse_tables_warn_and_name_the_monte_carlo_method():
    arms, groups = _two_kinds(0.8, n_arms=40, length=12)
    with pytest.warns(SparseTableWarning, match=r"Cochran's rule.*method='bootstrap'"):
        res = homogeneity_test(arms, order=1)          # every arm its own group
    assert res.small_expected > 0.2
    with pytest.warns(SparseTableWarning, match=r"method='permutation'"):
        homogeneity_test(arms, order=3, groups=groups)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        homogeneity_test(arms, order=1, groups=groups)   # dense: no warning
        homogeneity_test(arms, order=1, method="bootstrap", n_boot=9, random_state=0)


def test_groups_from_a_feature_column_and_full_df():
    df = pd.DataFrame({"id": np.repeat([1, 2, 3, 4], 6), "t": np.tile(range(6), 4),
                       "s": [0, 1, 1, 0, 1, 0] * 4, "site": np.repeat(["a", "b", "a", "b"], 6)})
    panel = Panel.from_frame(df, arm="id", time="t", state="s", features=["site"])
    with pytest.warns(SparseTableWarning):      # 20 transitions: sparse, on purpose
        res = homogeneity_test(panel, order=1, groups="site", parameters="full")
    assert res.n_groups == 2 and res.df == 2     # (G - 1) * 2 contexts * (k - 1)
    assert res.statistic == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    ({"groups": "site"}, r"groups='site' is not a feature column .*features=\['site'\]"),
    ({"groups": [0, 1]}, r"one label per arm \(3\)"),
    ({"groups": [0, 0, 0]}, r"only one group \(of groups\) has targets"),
    ({"groups": [0, None, 1]}, r"groups is missing for arm 1"),
    ({"method": "permutation"}, r"needs groups.*method='bootstrap'"),
    ({"parameters": "nonzero"}, r"'observed' or 'full' for the homogeneity test"),
    ({"method": "exact"}, r"method must be one of"),
    ({"method": "bootstrap", "n_boot": 0}, r"n_boot must be a positive integer"),
])
@pytest.mark.filterwarnings("ignore::markovtest.SparseTableWarning")
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        homogeneity_test([[0, 1, 1, 0], [1, 1, 0, 1], [0, 0, 1, 1]], order=1, **kwargs)


def test_summary_and_frame():
    arms, groups = _two_kinds(0.3)
    res = homogeneity_test(arms, groups=groups, method="permutation", n_boot=99,
                           random_state=3)
    frame = res.to_frame()
    assert frame.columns.tolist()[:3] == ["statistic", "pvalue", "df"]
    assert "boot_statistics" not in frame and len(frame) == 1
    for col in ("statistic", "pvalue", "df", "method", "order", "nobs", "n_groups",
                "parameters", "statistic_name", "n_boot", "small_expected", "min_expected"):
        assert frame.at[0, col] == getattr(res, col), col
    text = res.summary()
    assert text.startswith(f"Homogeneity test: do {res.n_groups} groups of arms share one "
                           f"order-{res.order} chain? (method permutation)")
    assert (f"G2: {res.statistic:.4f}   df: {res.df}   p-value: {res.pvalue:.4f} "
            "(permutation of the group labels, B=99)") in text
    assert f"targets: {res.nobs}" in text
    pearson = homogeneity_test(arms, groups=groups, method="pearson")
    assert f"X2: {pearson.statistic:.4f}" in pearson.summary()
