"""Hypothesis strategies: small ragged panels with gaps and actions."""

from hypothesis import assume
from hypothesis import strategies as st


@st.composite
def panels(draw, max_arms=4, max_len=25, max_k=3):
    k = draw(st.integers(1, max_k))
    n = draw(st.integers(1, max_arms))
    symbols = [None] + list(range(k)) * 5
    seqs, acts = [], []
    for _ in range(n):
        length = draw(st.integers(1, max_len))
        seqs.append(draw(st.lists(st.sampled_from(symbols), min_size=length, max_size=length)))
        acts.append(draw(st.lists(st.sampled_from([None, 0, 1, 0, 1, 0, 1]),
                                  min_size=length, max_size=length)))
    assume(any(s is not None for x in seqs for s in x))
    return seqs, acts
