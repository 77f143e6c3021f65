import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from markovtest import Panel, as_panel, fit_chain, transition_counts
from markovtest import _count_kernels as kern
from markovtest import counts as counts_mod

from . import brute
from .strategies import panels

MODES = ["none", "current", "history"]


def as_dict(tc):
    """TransitionCounts -> {context tuple: {label: count}} in brute's layout."""
    ctx = tc.context_frame()
    out = {}
    for i, row in enumerate(ctx.to_numpy().tolist()):  # rows of no columns at order 0
        out[tuple(row)] = {lab: int(n) for lab, n in zip(tc.labels, tc.counts[i], strict=True) if n}
    return out


def brute_dict(table):
    return {c: {s: n for s, n in row.items() if n} for c, row in table.items() if sum(row.values())}


@settings(max_examples=150, deadline=None)
@given(panels(), st.integers(0, 3), st.sampled_from(MODES), st.integers(0, 2))
def test_counts_match_brute_force(data, order, mode, extra_start):
    seqs, acts = data
    start = order + extra_start
    tc = transition_counts(seqs, order, actions=acts, action_context=mode, start=start)
    ref = brute.counts(seqs, acts, order, mode, start)
    assert as_dict(tc) == brute_dict(ref)
    assert tc.n_targets == sum(sum(r.values()) for r in ref.values())
    assert tc.loglik() == pytest.approx(brute.loglik(ref), abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(panels(), st.integers(1, 4), st.sampled_from(MODES))
def test_marginalized_counts_are_lower_order_on_common_sample(data, max_order, mode):
    seqs, acts = data
    top = transition_counts(seqs, max_order, actions=acts, action_context=mode)
    for h in range(max_order + 1):
        ref = brute.counts(seqs, acts, h, mode, max_order, sample_order=max_order)
        assert as_dict(top.marginalize(h)) == brute_dict(ref)


@settings(max_examples=60, deadline=None)
@given(panels(max_k=3), st.integers(0, 3))
def test_counts_sum_to_transitions_and_sparse_equals_dense(data, order):
    seqs, acts = data
    dense = transition_counts(seqs, order, actions=acts)
    old = counts_mod.DENSE_LIMIT
    counts_mod.DENSE_LIMIT = 0
    try:
        sparse = transition_counts(seqs, order, actions=acts)
    finally:
        counts_mod.DENSE_LIMIT = old
    assert dense.counts.sum() == dense.n_targets
    np.testing.assert_array_equal(dense.contexts, sparse.contexts)
    np.testing.assert_array_equal(dense.counts, sparse.counts)


def numpy_cells(codes, order, start):
    """Plain numpy twin of the kernel for one fully observed arm-major 2-D array, mode 0."""
    k = codes.max() + 1
    n_arms, n = codes.shape
    t = np.arange(max(start, order), n)
    ctx = np.zeros((n_arms, len(t)), dtype=np.int64)
    for j in range(order):
        ctx += codes[:, t - 1 - j] * k**j
    return np.sort((ctx * k + codes[:, t]).ravel())


@pytest.mark.parametrize("order", [0, 1, 3, 6])
def test_kernel_matches_numpy_twin(order):
    rng = np.random.default_rng(order)
    codes = rng.integers(0, 3, size=(5, 40)).astype(np.int64)
    cells = np.empty(codes.size, dtype=np.int64)
    n = kern.window_cells(codes, np.zeros_like(codes), 3, order, 0, order, False,
                          np.zeros(1, np.int64), cells)
    np.testing.assert_array_equal(np.sort(cells[:n]), numpy_cells(codes, order, order))


def test_contexts_never_cross_arms():
    # arm 0 ends with 1, arm 1 starts with 0: a crossing would create the pair 1 -> 0
    tc = transition_counts([[0, 0, 1], [0, 1, 1]], order=1)
    assert as_dict(tc) == {(0,): {0: 1, 1: 2}, (1,): {1: 1}}


def test_gap_breaks_context():
    tc = transition_counts([0, 1, None, 1, 0], order=1)
    assert as_dict(tc) == {(0,): {1: 1}, (1,): {0: 1}}


def test_labels_and_tables():
    tc = transition_counts(["lo", "hi", "hi", "lo"], order=1)
    assert tc.labels == ("hi", "lo")
    assert tc.table.loc["hi"].tolist() == [1, 1]
    assert tc.probabilities.loc["lo"].tolist() == [1.0, 0.0]


def test_history_and_current_contexts_decoded():
    tc = transition_counts([[0, 1, 1, 0]], actions=[[1, 0, 1, 0]], order=2,
                           action_context="history")
    assert list(tc.context_frame().columns) == ["s[t-1]", "s[t]", "a[t-1]", "a[t]"]
    assert as_dict(tc) == {(0, 1, 1, 0): {1: 1}, (1, 1, 0, 1): {0: 1}}


def test_n_params_conventions():
    # 3 symbols, order 1: contexts 0 and 1 observed, context 2 only as a target
    tc = transition_counts([0, 1, 0, 1, 2], order=1)
    assert tc.n_params("full") == 3 * 2
    assert tc.n_params("observed") == 2 * 2
    assert tc.n_params("nonzero") == (1 + 2) - 2


def test_bigger_alphabets_use_sparse_storage():
    rng = np.random.default_rng(5)
    x = rng.integers(0, 40, size=3000)
    # 40 whole-number values read as symbols only when declared (categories)
    panel = Panel(x[None].astype(float), categories=range(40))
    tc = transition_counts(panel, order=4)       # 40^5 cells > dense limit
    assert tc.n_possible_contexts * tc.k > counts_mod.DENSE_LIMIT
    ref = brute.counts([x.tolist()], None, 4)
    assert as_dict(tc) == brute_dict(ref)
    assert fit_chain(panel, order=4).llf == pytest.approx(brute.loglik(ref))


def test_as_panel_roundtrip_of_sequences():
    p = as_panel([[0, 1, None], [1]])
    assert p.states.shape == (2, 3)
    assert p.present.tolist() == [[True, True, True], [True, False, False]]
