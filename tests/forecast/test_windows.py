import numpy as np
import pandas as pd
import pytest

from forecast import WindowLayout, sliding_windows, split_arms
from markovtest import Panel, as_panel


def brute_windows(states, actions, feats, h, action_history, step_index):
    rows, ys = [], []
    for i, (s, a) in enumerate(zip(states, actions, strict=True)):
        for t in range(h - 1, len(s) - 1):
            need_s = [s[t - j] for j in range(h)] + [s[t + 1]]
            need_a = [a[t]] + ([a[t - j] for j in range(1, h)] if action_history else [])
            if any(v is None for v in need_s + need_a):
                continue
            row = [s[t - j] for j in range(h)]
            if action_history:
                row += [a[t - j] for j in range(1, h)]
            row.append(a[t])
            row += list(feats[i]) if feats is not None else []
            if step_index:
                row.append(t)
            rows.append(row)
            ys.append(s[t + 1])
    return np.array(rows, dtype=float), np.array(ys)


@pytest.mark.parametrize("h", [1, 2, 4])
@pytest.mark.parametrize("action_history", [True, False])
@pytest.mark.parametrize("step_index", [True, False])
def test_windows_match_brute_force(h, action_history, step_index):
    rng = np.random.default_rng(h)
    states = [[None if rng.random() < 0.1 else float(rng.random()) for _ in range(n)]
              for n in (12, 7, 3, 15)]
    actions = [[None if rng.random() < 0.1 else int(rng.integers(0, 2)) for _ in s]
               for s in states]
    feats = rng.normal(size=(4, 2))
    panel = as_panel(states, actions=actions)
    panel.features = pd.DataFrame(feats, columns=["f1", "f2"], index=panel.arms)
    layout = WindowLayout(h, action_history, ("f1", "f2"), step_index)
    w = sliding_windows(panel, layout)
    X, y = brute_windows(states, actions, feats, h, action_history, step_index)
    np.testing.assert_allclose(w.X, X)
    np.testing.assert_allclose(w.y, y)
    assert w.X.shape[1] == len(layout.names)


def test_split_by_arm_is_seeded_and_disjoint():
    p = as_panel(np.random.default_rng(0).random((50, 5)), actions=np.zeros((50, 5)))
    a = split_arms(p, random_state=3)
    b = split_arms(p, random_state=3)
    assert [x.n_arms for x in a] == [32, 8, 10]
    assert all(np.array_equal(x.arms, y.arms) for x, y in zip(a, b, strict=True))
    assert sorted(np.concatenate([x.arms for x in a]).tolist()) == list(range(50))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"fractions": (0.5, 0.5, 0.5)}, "two or more positive shares summing to 1"),
     ({"fractions": (1.0, 0.0)}, "two or more positive shares"),
     ({"fractions": (0.98, 0.01, 0.01)}, "too few to split")],
)
def test_split_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        split_arms(as_panel([[0.5, 0.4]] * 10), **kwargs)


def test_window_bad_input():
    p = as_panel([[0.5, 0.4, 0.3]], actions=[[0, 1, 0]])
    with pytest.raises(ValueError, match="no training window: no arm has 5 consecutive"):
        sliding_windows(p, WindowLayout(4))
    with pytest.raises(ValueError, match="history must be an integer >= 1"):
        WindowLayout(0)
    with pytest.raises(ValueError, match="requested but the panel has no features"):
        sliding_windows(p, WindowLayout(1, features=("age",)))
    p.features = pd.DataFrame({"age": [30.0]}, index=p.arms)
    with pytest.raises(ValueError,
                       match=r"unknown feature column\(s\) 'agee'; the panel has 'age'"):
        sliding_windows(p, WindowLayout(1, features=("agee",)))
    with pytest.raises(ValueError, match="no actions"):
        sliding_windows(as_panel([[0.5, 0.4, 0.3]]), WindowLayout(1))
    with pytest.raises(ValueError, match=r"states must lie in \[0, 1\]; found 30.0"):
        sliding_windows(as_panel([[30.0, 0.4]], actions=[[0, 0]]), WindowLayout(1))
    q = Panel([[0.5, 0.4]], [[0, 1]], features=pd.DataFrame({"g": ["x"]}))
    with pytest.raises(ValueError, match="feature column 'g' is not numeric"):
        sliding_windows(q, WindowLayout(1, features=("g",)))
    q = Panel([[0.5, 0.4]], [[0, 1]], features=pd.DataFrame({"g": [np.nan]}))
    with pytest.raises(ValueError, match="feature column 'g' is missing for arm 0"):
        sliding_windows(q, WindowLayout(1, features=("g",)))
