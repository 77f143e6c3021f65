"""Brute-force twins of markovtest's counting, likelihoods and tests (plain Python loops).

Independent of the package: trajectories are lists with None for missing; contexts are
tuples (oldest state first, then the action(s)).
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict


def window_ok(x, a, t, order, mode):
    """Whether target t has a complete order-``order`` context."""
    if t - order < 0 or x[t] is None:
        return False
    if any(x[j] is None for j in range(t - order, t)):
        return False
    if mode == "current" and (t < 1 or a[t - 1] is None):
        return False
    if mode == "history" and any(a[j] is None for j in range(t - order, t)):
        return False
    return True


def context(x, a, t, order, mode):
    states = tuple(x[t - order: t])
    if mode == "current":
        return states + (a[t - 1],)
    if mode == "history":
        return states + tuple(a[t - order: t])
    return states


def counts(seqs, acts, order, mode="none", start=None, sample_order=None):
    """{context: Counter(next)} over every target valid at ``sample_order`` (>= order)."""
    sample_order = order if sample_order is None else sample_order
    start = sample_order if start is None else start
    out = defaultdict(Counter)
    for i, x in enumerate(seqs):
        a = acts[i] if acts is not None else [None] * len(x)
        for t in range(start, len(x)):
            if window_ok(x, a, t, sample_order, mode):
                out[context(x, a, t, order, mode)][x[t]] += 1
    return out


def loglik(table):
    total = 0.0
    for row in table.values():
        n = sum(row.values())
        total += sum(c * math.log(c / n) for c in row.values() if c)
    return total


def suffix(ctx, order, mode):
    """Order-(order-1) context of an order-``order`` context."""
    if mode == "current":
        return ctx[1:order] + ctx[order:]
    if mode == "history":
        return ctx[1:order] + ctx[order + 1:]
    return ctx[1:]


def nested_test(seqs, acts, order, mode="none", start=None):
    """G², X² and the 'observed' df of order ``order`` against ``order + 1``."""
    high = counts(seqs, acts, order + 1, mode, start)
    low = counts(seqs, acts, order, mode, start, sample_order=order + 1)
    g2 = 2 * (loglik(high) - loglik(low))
    x2 = 0.0
    ext = defaultdict(set)
    for c_high, row in high.items():
        c_low = suffix(c_high, order + 1, mode)
        ext[c_low].add(c_high)
        n_high = sum(row.values())
        lrow = low[c_low]
        n_low = sum(lrow.values())
        for sym, n_sym in lrow.items():
            e = n_high * n_sym / n_low
            x2 += (row.get(sym, 0) - e) ** 2 / e
    df = sum((len(ext[c]) - 1) * (len([s for s, v in low[c].items() if v]) - 1) for c in low)
    return g2, x2, df


def heldout(train_seqs, train_acts, test_seqs, test_acts, order, max_order, mode, alpha, k):
    """Held-out log-likelihood with additive smoothing and back-off to shorter contexts."""
    tables = [counts(train_seqs, train_acts, h, mode, max_order, max_order)
              for h in range(order + 1)]
    symbols = sorted({s for x in train_seqs + test_seqs for s in x if s is not None})
    total = 0.0
    for i, x in enumerate(test_seqs):
        a = test_acts[i] if test_acts is not None else [None] * len(x)
        for t in range(max_order, len(x)):
            if not window_ok(x, a, t, max_order, mode):
                continue
            p = 1.0 / k
            for h in range(order + 1):   # from order 0 up: the longest seen context wins
                row = tables[h].get(context(x, a, t, h, mode))
                if row:
                    n = sum(row.values())
                    p = (row.get(x[t], 0) + alpha) / (n + k * alpha)
            total += math.log(p)
    del symbols
    return total


def nested_tables(seqs, acts, order, mode="none", start=None, high_order=None):
    """{order-``order`` context: {order-``high_order`` context: Counter(next)}} on the
    targets of ``high_order`` (default ``order + 1``)."""
    high_order = order + 1 if high_order is None else high_order
    high = counts(seqs, acts, high_order, mode, start)
    out = defaultdict(dict)
    for c_high, row in high.items():
        c_low = c_high
        for j in range(high_order, order, -1):
            c_low = suffix(c_low, j, mode)
        out[c_low][c_high] = row
    return out


def cochran(seqs, acts, order, mode="none"):
    """Share of expected counts below 5 and the smallest one, over the tables of the test of
    ``order`` against ``order + 1`` with at least two extensions and two next states."""
    expected = []
    for rows in nested_tables(seqs, acts, order, mode).values():
        col = Counter()
        for row in rows.values():
            col.update(row)
        nxt = [s for s, v in col.items() if v]
        if len(rows) < 2 or len(nxt) < 2:
            continue
        n = sum(col.values())
        for row in rows.values():
            for s in nxt:
                expected.append(sum(row.values()) * col[s] / n)
    if not expected:
        return 0.0, math.inf
    return sum(e < 5 for e in expected) / len(expected), min(expected)


def nonzero_params(table):
    """Berchtold & Raftery: non-zero estimated probabilities minus contexts."""
    return sum(1 for row in table.values() for v in row.values() if v) - len(table)


def g2_of(rows):
    """G² of one (extension x next) table {extension: Counter(next)}."""
    col = Counter()
    for row in rows.values():
        col.update(row)
    n = sum(col.values())
    total = 0.0
    for row in rows.values():
        r = sum(row.values())
        for s, o in row.items():
            if o:
                total += 2 * o * math.log(o / (r * col[s] / n))
    return total


def _tables_with_margins(rows, cols):
    """Every non-negative integer table with the given row and column sums."""
    if len(rows) == 1:
        yield [list(cols)]
        return
    def fill(j, left, cols_left, acc):
        if j == len(cols) - 1:
            if left <= cols_left[j]:
                yield acc + [left]
            return
        for v in range(min(left, cols_left[j]) + 1):
            yield from fill(j + 1, left - v, cols_left, acc + [v])
    for first in fill(0, rows[0], cols, []):
        rest = [c - v for c, v in zip(cols, first, strict=True)]
        for tail in _tables_with_margins(rows[1:], rest):
            yield [first] + tail


def exact_conditional_pvalue(seqs, acts, order, mode="none"):
    """P(sum of table G² >= observed) with every table drawn independently from the
    multivariate hypergeometric law given its margins, by full enumeration."""
    return exact_tables_pvalue(nested_tables(seqs, acts, order, mode))


def exact_tables_pvalue(tables):
    """The exact conditional p-value of the summed G² of {context: {row: Counter(next)}}."""
    dist = {0.0: 1.0}
    observed = 0.0
    for rows in tables.values():
        col = Counter()
        for row in rows.values():
            col.update(row)
        syms = sorted(s for s, v in col.items() if v)
        r = [sum(row.values()) for row in rows.values()]
        c = [col[s] for s in syms]
        n = sum(r)
        observed += g2_of(rows)
        law = defaultdict(float)
        const = (sum(math.lgamma(v + 1) for v in r) + sum(math.lgamma(v + 1) for v in c)
                 - math.lgamma(n + 1))
        for tab in _tables_with_margins(r, c):
            logp = const - sum(math.lgamma(v + 1) for line in tab for v in line)
            t = g2_of({i: Counter(dict(zip(syms, line, strict=True)))
                       for i, line in enumerate(tab)})
            law[round(t, 9)] += math.exp(logp)
        new = defaultdict(float)
        for a, pa in dist.items():
            for b, pb in law.items():
                new[round(a + b, 9)] += pa * pb
        dist = new
    return sum(p for t, p in dist.items() if t >= observed - 1e-7)


def homogeneity(seqs, acts, groups, order, mode="none"):
    """(G2, X2, df) of the test that the groups share one order-``order`` chain.

    ``groups`` holds one label per sequence; df is sum_c (r_c - 1)(s_c - 1) over contexts.
    """
    by_group = defaultdict(list)
    for i, g in enumerate(groups):
        by_group[g].append(i)
    tables = {}
    for g, idx in by_group.items():
        tables[g] = counts([seqs[i] for i in idx],
                           None if acts is None else [acts[i] for i in idx], order, mode)
    return _grouped_tests(tables)


def stationarity(seqs, acts, block_of, order, mode="none"):
    """(G2, X2, df) of the test that every time block has the same order-``order`` chain.

    ``block_of(i, t)`` is the block of target ``t`` of sequence ``i``; each transition is
    counted in the block of its target, and the blocks play the groups of
    :func:`homogeneity`.
    """
    return _grouped_tests(block_tables(seqs, acts, block_of, order, mode))


def block_tables(seqs, acts, block_of, order, mode="none"):
    """{block: {context: Counter(next)}}, every transition in the block of its target."""
    tables = defaultdict(lambda: defaultdict(Counter))
    for i, x in enumerate(seqs):
        a = acts[i] if acts is not None else [None] * len(x)
        for t in range(order, len(x)):
            if window_ok(x, a, t, order, mode):
                tables[block_of(i, t)][context(x, a, t, order, mode)][x[t]] += 1
    return tables


def _grouped_tests(tables):
    """(G2, X2, df) of {group: {context: Counter(next)}} against one pooled chain."""
    pooled = defaultdict(Counter)
    for tab in tables.values():
        for c, row in tab.items():
            pooled[c].update(row)
    g2 = x2 = 0.0
    df = 0
    for c, prow in pooled.items():
        n_c = sum(prow.values())
        active = [g for g in tables if sum(tables[g].get(c, Counter()).values()) > 0]
        nexts = [j for j, v in prow.items() if v > 0]
        df += (len(active) - 1) * (len(nexts) - 1)
        for g in active:
            row = tables[g][c]
            n_gc = sum(row.values())
            for j in nexts:
                e = n_gc * prow[j] / n_c
                o = row.get(j, 0)
                x2 += (o - e) ** 2 / e
                if o:
                    g2 += 2 * o * math.log(o / e)
    return g2, x2, df


def goodness_of_fit(seqs, acts, chain, order, mode="none"):
    """(G2, X2, df) of the transitions against ``chain`` {context tuple: {next: p}}.

    df is the sum over observed contexts of (next states with p > 0) - 1.
    """
    table = counts(seqs, acts, order, mode)
    g2 = x2 = 0.0
    df = 0
    for c, row in table.items():
        n_c = sum(row.values())
        p = chain[c]
        allowed = [j for j, v in p.items() if v > 0]
        df += len(allowed) - 1
        for j in allowed:
            e = n_c * p[j]
            o = row.get(j, 0)
            x2 += (o - e) ** 2 / e
            if o:
                g2 += 2 * o * math.log(o / e)
    return g2, x2, df
