"""The reading map: its rows against separate simulations, the paper's pattern, bad axes."""

import warnings

import numpy as np
import pandas as pd
import pytest

from policy import SyntheticConfig, WhittlePolicy, make_policy, simulate
from policy.cli import main
from policy.core.exceptions import NonIndexableWarning
from policy.synthetic.agents import feature_columns
from policy.synthetic.reading_map import (
    MAP_BASELINES,
    MAP_DEFAULTS,
    MAP_EXTRA,
    _point_policies,
    matches_paper,
    reading_map,
    reading_points,
)
from policy.synthetic.simulation import synthetic_forecaster

SMALL = {"runs": 2, "n_arms": 12, "budget": 2, "horizon": 4}
MODEL = "knn"  # the cheap forecaster: the plumbing, not the forecaster, is under test


def _separately(point: dict) -> pd.DataFrame:
    """The point's comparison built by hand: every policy named, one simulate call."""
    feats = feature_columns(SyntheticConfig(feature=point["feature"]))
    whittle = {"n_clusters": point["n_clusters"], "reward": point["reward"],
               "unseen": point["unseen"], "features": feats}
    pols = {"TARI": make_policy("tari", synthetic_forecaster(MODEL, feats), features=feats,
                                horizon=SMALL["horizon"]),
            "Whittle": WhittlePolicy(**whittle),
            "Whittle 5 bins": WhittlePolicy(bins=5, **whittle),
            "Whittle 9 bins": WhittlePolicy(bins=9, **whittle),
            **{f"Whittle h={h}": WhittlePolicy(order=h, **whittle) for h in (2, 3, 5)},
            "round-robin": make_policy("round-robin"), "random": make_policy("random")}
    cfg = {"feature": point["feature"], "feature_noise": point["feature_noise"]}
    with warnings.catch_warnings():  # the map counts these; here they do not matter
        warnings.simplefilter("ignore", NonIndexableWarning)
        res = simulate(pols, n_arms=SMALL["n_arms"], budget=SMALL["budget"],
                       horizon=SMALL["horizon"], runs=SMALL["runs"], n_train=point["n_train"],
                       train_config=SyntheticConfig(**cfg),
                       test_config=SyntheticConfig.test(**cfg))
    return res.improvement("TARI")


def test_rows_equal_separate_simulations():
    centre = {"n_train": 60}
    extra = ({"n_clusters": 1, "reward": "lower", "feature": "index", "feature_noise": 0.5},)
    tab = reading_map({"unseen": ("stay",)}, (), extra, centre=centre, forecaster=MODEL,
                      **SMALL)
    assert tab.index.tolist() == ["centre", "unseen=stay",
                                  "feature=index, feature_noise=0.5, n_clusters=1, "
                                  "reward=lower"]
    for label, row in tab.iterrows():
        point = {axis: row[axis] for axis in MAP_DEFAULTS}
        imp = _separately(point)
        for name in MAP_BASELINES:
            assert row[f"vs {name}"] == pytest.approx(imp.loc[name, "mean"], nan_ok=True), \
                (label, name)
            assert row[f"vs {name} low"] == pytest.approx(imp.loc[name, "ci_low"],
                                                          nan_ok=True), (label, name)
        leads = pd.Series({n: row[f"vs {n}"] for n in MAP_BASELINES})
        assert {k: row[k] for k in ("pattern", "headline", "matches")} == matches_paper(leads)
    # the Whittle settings reach the Whittle policies only: TARI's lead over round-robin is
    # the same wherever only a Whittle reading changed
    assert tab.loc["unseen=stay", "vs round-robin"] == tab.loc["centre", "vs round-robin"]


def test_whittle_readings_reach_every_whittle_variant_only():
    point = {**MAP_DEFAULTS, "n_clusters": 6, "reward": "indicator", "unseen": "uniform",
             "feature": "index"}
    pols = _point_policies(point, horizon=4)
    assert list(pols) == ["TARI", *MAP_BASELINES]
    whittle = [p for p in pols.values() if isinstance(p, WhittlePolicy)]
    assert len(whittle) == 6
    assert {(p.n_clusters, p.reward, p.unseen, p.features) for p in whittle} == {
        (6, "indicator", "uniform", ("feature",))}
    assert sorted((p.bins or 2, p.order) for p in whittle) == [
        (2, 1), (2, 2), (2, 3), (2, 5), (5, 1), (9, 1)]


PAPER_LEADS = pd.Series({"Whittle": 44.2, "Whittle 5 bins": 114.8, "Whittle 9 bins": 138.1,
                         "Whittle h=2": 67.0, "Whittle h=3": 69.6, "Whittle h=5": 144.2,
                         "round-robin": 102.5, "random": 128.6})


@pytest.mark.parametrize(("change", "pattern", "headline"), [
    ({}, True, True),
    ({"Whittle 9 bins": 100.0}, False, True),      # 9 bins no longer worse than 5
    ({"Whittle 5 bins": 40.0}, False, True),       # 5 bins better than binary
    ({"Whittle h=3": 150.0}, False, True),         # h = 5 no longer the worst
    ({"Whittle h=2": 40.0}, False, True),
    ({"random": 100.0}, False, True),              # random ahead of round-robin
    ({"Whittle": 22.1}, True, True),               # the tolerance's edges: 44.2 (1 -+ 0.5)
    ({"Whittle": 66.3}, True, True),
    ({"Whittle": 22.0}, True, False),
    ({"Whittle": 66.5}, True, False),
    ({"Whittle": -5.0}, False, False),
])
def test_matches_paper(change, pattern, headline):
    leads = PAPER_LEADS.copy()
    for k, v in change.items():
        leads[k] = v
    assert matches_paper(leads) == {"pattern": pattern, "headline": headline,
                                    "matches": pattern and headline}


def test_matches_paper_errors():
    with pytest.raises(ValueError, match="lack the baseline.*random"):
        matches_paper(PAPER_LEADS.drop("random"))
    with pytest.raises(ValueError, match="tolerance must be in"):
        matches_paper(PAPER_LEADS, tolerance=2)


def test_default_points():
    pts = reading_points(extra=MAP_EXTRA)
    assert pts[0] == MAP_DEFAULTS
    # noise x form grid (8), then the other axes' non-default values one at a time
    # (clusters 1, 2, 6; population 90, 300, 3000; three rewards; two fills), then the extras
    assert len(pts) == 8 + 3 + 3 + 3 + 2 + len(MAP_EXTRA)
    assert len({tuple(sorted(p.items())) for p in pts}) == len(pts)
    assert {(p["feature"], p["feature_noise"]) for p in pts[:8]} == {
        (f, s) for f in ("type", "index") for s in (0.25, 0.6, 1.0, 1.5)}
    assert all(sum(p[a] != MAP_DEFAULTS[a] for a in p) == 1 for p in pts[8:19])
    assert all(sum(p[a] != MAP_DEFAULTS[a] for a in p) >= 2 for p in pts[19:])


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"axes": {"noise": (1.0,)}}, "unknown axis 'noise'"),
    ({"axes": {"reward": ("mean",)}}, "axis 'reward': value must be one of"),
    ({"axes": {"feature": ("onehot",)}}, "axis 'feature': value must be one of"),
    ({"axes": {"n_train": (0,)}}, "axis 'n_train': value must be a positive integer; got 0"),
    ({"axes": {"n_clusters": (2.5,)}}, "axis 'n_clusters': value must be a positive integer"),
    ({"axes": {"feature_noise": (-1.0,)}}, "axis 'feature_noise': value must be a number >= 0"),
    ({"axes": {"unseen": "stay"}}, "axis 'unseen': give a non-empty sequence"),
    ({"axes": {"unseen": ()}}, "axis 'unseen': give a non-empty sequence"),
    ({"axes": {"unseen": ("stay",)}, "grids": (("unseen", "reward"),)},
     "grid .* names axes not swept: reward"),
    ({"axes": {}, "extra": ({"clusters": 2},)}, "unknown axis 'clusters'"),
    ({"axes": {}, "centre": {"n_train": -3}}, "axis 'n_train': value must be a positive"),
])
def test_bad_axes_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        reading_points(**kwargs)


def test_reading_map_checks_before_simulating():
    with pytest.raises(ValueError, match="budget"):
        reading_map({}, (), (), n_arms=5, budget=9)
    with pytest.raises(ValueError, match="tolerance must be in"):
        reading_map({}, (), (), tolerance=-1)


def test_cli_map_refuses_what_it_does_not_take(capsys):
    assert main(["reproduce", "map", "--sensitivity", "--no-grid"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["tari reproduce: error: map does not take --no-grid, --sensitivity "
                   "(synthetic only)"]


def test_points_keep_their_types():
    # the map's rows carry the readings as given, numbers as numbers
    pts = reading_points({"n_train": (300,)}, ())
    assert isinstance(pts[1]["n_train"], int) and np.isclose(pts[1]["feature_noise"], 0.25)
