"""Random Whittle arms for the tests: a dense or sparse arm, and a binary order-h chain's
expanded state space."""

import numpy as np


def random_arm(rng, n, sparse=False):
    P = rng.dirichlet(np.ones(n) * (0.3 if sparse else 1.0), size=(2, n))
    R = rng.random(n)
    return P, R


def history_arm(rng, h):
    """Expanded state space of a binary order-h chain: state = last h bits, newest lowest."""
    n = 2**h
    p1 = rng.uniform(0.05, 0.95, size=(2, n))     # P(next = 1 | context, action)
    P = np.zeros((2, n, n))
    for a in range(2):
        for s in range(n):
            base = (s << 1) & (n - 1)
            P[a, s, base | 1] += p1[a, s]
            P[a, s, base] += 1 - p1[a, s]
    R = (np.arange(n) & 1).astype(float)          # reward: the current state engages
    return P, R
