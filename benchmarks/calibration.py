"""Calibration study of markovtest's order tests and order-selection criteria.

Size at the 5 % level (test of the true order p against p+1), power (p-1 against p) and
the accuracy of every ``select_order(...).selected`` criterion, over simulated panels:

* k in {2, 3, 4} symbols, true order p in {1, 2, 3}; a fresh chain per panel, every row
  of its transition matrix drawn from Dirichlet(1, ..., 1) (so the cells of a panel mix
  common and rare transitions, as real data do); the first p states of every arm uniform;
* designs "dense" (50 arms x 200 steps) and "sparse" (400 arms x 15 steps);
* with an action column (0/1 with probability 1/2, unrelated to the states; the tests then
  condition on the current action, the toolkit's default) and without;
* methods: asymptotic "g2" and "pearson" (df convention "observed", the default),
  "bootstrap" (parametric, B = 99) and, after issue 10, "conditional" (Monte-Carlo
  conditional test, B = 99) and "auto" (the default: asymptotic G² where Cochran's rule
  holds, conditional otherwise);
* order selection with ``max_order=4`` and 5-fold cross-validation over arms.

Every panel's seed is fixed (SeedSequence of the cell), so a run is reproducible. Run::

    OMP_NUM_THREADS=1 nice -n 10 python benchmarks/calibration.py --label after
    # today's behaviour, from a read-only checkout of the code before issue 10:
    git worktree add /tmp/wt10-before 8a2d026
    OMP_NUM_THREADS=1 PYTHONPATH=/tmp/wt10-before nice -n 10 \\
        python benchmarks/calibration.py --label before

It writes ``benchmarks/results/calibration_tests_LABEL.csv`` (rejection rates) and
``benchmarks/results/calibration_selection_LABEL.csv`` (share of panels on which each
criterion selects the true order, and the mean selected order). ``--issue-check`` instead
runs the data sets of issue 10's first paragraph (order-2 chain, 3 symbols, 400 arms of
12-24 steps, an unrelated 0/1 action column) through the ``markovtest`` command.
"""

from __future__ import annotations

import argparse
import inspect
import io
import time
import warnings
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

import markovtest.order as mo
from markovtest import markov_test, select_order

RESULTS = Path(__file__).parent / "results"
DESIGNS = {"dense": (50, 200, 200), "sparse": (400, 15, 15)}
LEVEL = 0.05


def random_chain(k: int, order: int, rng: np.random.Generator) -> np.ndarray:
    """An order-``order`` chain: one Dirichlet(1) row of next-state probabilities per context."""
    return rng.dirichlet(np.ones(k), size=k**order)


def simulate_panel(
    probs: np.ndarray, k: int, order: int, n_arms: int, lengths: tuple[int, int],
    actions: bool, rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray | None]:
    """States (n_arms, max_len; NaN after each arm's end) and actions, vectorised over arms.

    Context id = sum_j x[t-1-j] k**j; arm lengths uniform on ``lengths`` (inclusive).
    """
    n = rng.integers(lengths[0], lengths[1] + 1, size=n_arms)
    width = int(n.max())
    x = np.zeros((n_arms, width), dtype=np.int64)
    x[:, :order] = rng.integers(0, k, size=(n_arms, order))
    cum = np.cumsum(probs, axis=1)
    powers = k ** np.arange(order)
    u = rng.random((n_arms, width))
    for t in range(order, width):
        ctx = x[:, t - order:t][:, ::-1] @ powers if order else np.zeros(n_arms, np.int64)
        x[:, t] = np.minimum((u[:, t, None] > cum[ctx]).sum(axis=1), k - 1)
    states = x.astype(float)
    gone = np.arange(width)[None, :] >= n[:, None]
    states[gone] = np.nan
    if not actions:
        return states, None
    acts = rng.integers(0, 2, size=(n_arms, width)).astype(float)
    acts[gone] = np.nan
    return states, acts


def has_new_api() -> bool:
    return "conditional" in (inspect.getdoc(markov_test) or "")


def _pvalue(states, acts, h, method, n_boot, seed):
    """p-value of h vs h+1 and whether a sparse-table warning was raised (None: no test)."""
    name, _, when = method.partition(":")
    kw = {"n_boot": n_boot, "random_state": seed} if name in (
        "bootstrap", "conditional", "auto") else {}
    prior = getattr(mo, "BOOT_PRIOR", None)
    if when == "before":  # today's bootstrap: the unsmoothed fitted chain
        mo.BOOT_PRIOR = 0.0
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = markov_test(states, order=h, method=name, actions=acts, **kw)
    except ValueError:
        return None
    finally:
        if prior is not None:
            mo.BOOT_PRIOR = prior
    return res.pvalue, any("sparse" in str(w.message).lower() for w in caught)


def run_tests(states, acts, p, methods, n_boot, seed, high_null=None, power=True):
    """p-values (and sparse-table warnings) of p vs p+1 (size) and p-1 vs p (power), or
    with ``high_null`` only of that (true) null against the next order (kind "size high")."""
    out = []
    plan = (("size", p), ("power", p - 1)) if high_null is None else (
        ("size high", high_null),)
    plan = plan if power else plan[:1]
    for kind, h in plan:
        for m in methods:
            if kind == "power" and m.startswith("bootstrap"):
                continue  # the bootstrap's cost goes to its size, the question of issue 10
            got = _pvalue(states, acts, h, m, n_boot, seed)
            if got is not None:
                out.append({"kind": kind, "h": h, "method": m.replace(":", " "),
                            "pvalue": got[0], "warned": got[1]})
    return out


#: Candidate levels of the test criterion, evaluated on the same p-values (``p_vs_max``):
#: a fixed level, Bonferroni over the max_order tests, and Good's (1982) standardisation
#: to 100 targets, ``level * sqrt(100 / n)`` (a level that shrinks with n: consistent).
LEVEL_RULES = {
    "0.05": lambda n, m: 0.05, "0.01": lambda n, m: 0.01,
    "bonferroni": lambda n, m: 0.05 / m,
    "sqrt_n": lambda n, m: min(0.05, 0.05 * np.sqrt(100 / n)),
}


def smallest_kept(table: pd.DataFrame, level: float, with_next: bool = False) -> int:
    """The smallest h whose test against max_order is not rejected at ``level``; with
    ``with_next``, the smallest h for which neither the test against max_order nor the
    test against h+1 rejects at ``level / 2`` (Bonferroni over the two tests of "order
    <= h")."""
    top = int(table.index.max())
    if with_next:
        p = np.minimum(table["p_vs_max"].to_numpy()[:-1], table["pvalue"].to_numpy()[1:])
        return min((h for h in range(top) if not p[h] <= level / 2), default=top)
    return min((h for h in range(top) if not table.loc[h, "p_vs_max"] <= level),
               default=top)


def run_selection(states, acts, max_order, n_boot, seed, cv=5):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        kw = {"n_boot": n_boot} if has_new_api() else {}
        res = select_order(states, max_order=max_order, actions=acts, cv=cv,
                           random_state=seed, **kw)
    sel = dict(res.selected)
    if has_new_api():  # today's rule: the highest order whose test against h-1 rejects
        rejected = [h for h in range(1, max_order + 1) if res.table.loc[h, "p_g2"] < LEVEL]
        sel["test before"] = max(rejected, default=0)
        # the forward rule, for comparison: raise h while h-1 vs h rejects
        fwd = 0
        while fwd < max_order and res.table.loc[fwd + 1, "pvalue"] <= LEVEL:
            fwd += 1
        sel["test forward"] = fwd
        for name, rule in LEVEL_RULES.items():
            sel[f"test {name}"] = smallest_kept(res.table, rule(res.nobs, max_order))
        for name in ("0.05", "sqrt_n"):
            sel[f"test {name}+next"] = smallest_kept(
                res.table, LEVEL_RULES[name](res.nobs, max_order), with_next=True)
    return sel


def run_cv_rules(states, acts, max_order, seed, cv=5):
    """``selected["cv"]`` of ``select_order(..., cv=cv, random_state=seed)`` under each rule:
    "max" (the largest held-out log-likelihood), "1se" (SE paired over arms, the default)
    "1se fold" (the same rule with the SE paired over the ``cv`` folds) and "1se unpaired"
    (the SE of the best order's own score over arms, not of the differences)."""
    from markovtest.counts import encode
    from markovtest.heldout import cv_loglik_by_arm, folds_by_arm, one_se_rule

    enc = encode(states, acts)
    by_arm, n_arm = cv_loglik_by_arm(enc, max_order, max_order, cv, 0.5, seed)
    folds = np.stack([by_arm[rows].sum(axis=0)
                      for rows in folds_by_arm(enc.n_arms, cv, seed)])
    units = by_arm[n_arm > 0]
    total = units.sum(axis=0)
    best = int(np.argmax(total))   # unpaired: the SE of the best order's own total
    se_best = np.sqrt(len(units)) * units[:, best].std(ddof=1)
    return {"cv": best, "cv 1se": one_se_rule(units)[0], "cv 1se fold": one_se_rule(folds)[0],
            "cv 1se unpaired": int(np.flatnonzero(total[best] - total <= se_best)[0])}


def study(args: argparse.Namespace) -> None:
    new = has_new_api()
    methods = ["g2", "pearson", "bootstrap"] + (
        ["bootstrap:before", "conditional", "auto"] if new else [])
    rows, sel_rows = [], []
    act_choices = {"both": (False, True), "no": (False,), "yes": (True,)}[args.actions]
    cells = [(k, p, d, a) for d in args.designs for a in act_choices
             for k in args.k for p in args.orders
             if args.high_null is None or p < args.high_null]
    lo_b, hi_b = stats.binom.interval(0.95, args.reps, LEVEL)
    header = (f"# python benchmarks/calibration.py --label {args.label} --reps {args.reps} "
              f"--n-boot {args.n_boot} --n-boot-select {args.n_boot_select} "
              f"--max-order {args.max_order} --designs {' '.join(args.designs)} --k "
              f"{' '.join(map(str, args.k))} --orders {' '.join(map(str, args.orders))} "
              f"--actions {args.actions} --boot-k {' '.join(map(str, args.boot_k))}"
              f"{'' if args.high_null is None else f' --high-null {args.high_null}'}"
              f"{'' if args.seed_base is None else f' --seed-base {args.seed_base}'}"
              f"{'' if args.methods is None else ' --methods ' + ' '.join(args.methods)}"
              f"{' --no-power' if args.no_power else ''}"
              f"{' --no-selection' if args.no_selection else ''}"
              f"{' --no-tests' if args.no_tests else ''}"
              f"{' --cv-only' if args.cv_only else ''}; "
              f"reject when p <= 0.05; binomial 95 % band "
              f"around 5 % for {args.reps} panels: [{lo_b / args.reps:.3f}, "
              f"{hi_b / args.reps:.3f}]\n")
    RESULTS.mkdir(exist_ok=True)
    paths = {name: RESULTS / f"calibration_{name}_{args.label}.csv"
             for name in (("selection",) if args.cv_only else ("tests", "selection"))}
    for path in paths.values():
        path.write_text(header, encoding="utf-8")
    t0 = time.perf_counter()
    for ci, (k, p, design, act) in enumerate(cells):
        n_arms, lo, hi = DESIGNS[design]
        entropy = [k, p, list(DESIGNS).index(design), int(act)]
        # --seed-base: fresh panels (a re-run of a cell on seeds the first study never used)
        seeds = np.random.SeedSequence(
            entropy if args.seed_base is None else [args.seed_base, *entropy]).spawn(args.reps)
        tests, sel = [], []
        for ss in seeds:
            rng = np.random.default_rng(ss)
            probs = random_chain(k, p, rng)
            states, acts = simulate_panel(probs, k, p, n_arms, (lo, hi), act, rng)
            seed = int(rng.integers(2**31))
            use = [m for m in methods if (k in args.boot_k or not m.startswith("bootstrap"))
                   and (args.methods is None or m in args.methods)]
            if not (args.no_tests or args.cv_only):
                tests += run_tests(states, acts, p, use, args.n_boot, seed, args.high_null,
                                   not args.no_power)
            if args.cv_only:
                sel.append(run_cv_rules(states, acts, args.max_order, seed))
            elif args.high_null is None and not args.no_selection:
                sel.append(run_selection(states, acts, args.max_order, args.n_boot_select,
                                         seed))
        t = pd.DataFrame(tests, columns=["kind", "h", "method", "pvalue", "warned"])
        for (kind, m), g in t.groupby(["kind", "method"], sort=False):
            rej = g["pvalue"] <= LEVEL
            quiet = ~g["warned"]
            rows.append({
                "design": design, "actions": act, "k": k, "true_order": p, "test": kind,
                "h": int(g["h"].iloc[0]), "method": m, "n_panels": len(g),
                "reject": rej.mean(), "warned": g["warned"].mean(),
                "reject_unwarned": rej[quiet].mean() if quiet.any() else np.nan,
                "n_unwarned": int(quiet.sum()),
            })
        s = pd.DataFrame(sel)
        for crit in s.columns if sel else ():
            sel_rows.append({"design": design, "actions": act, "k": k, "true_order": p,
                             "criterion": crit, "n_panels": len(s),
                             "correct": (s[crit] == p).mean(), "under": (s[crit] < p).mean(),
                             "over": (s[crit] > p).mean(), "mean_selected": s[crit].mean()})
        for name, new_rows in (("tests", rows), ("selection", sel_rows)):
            if not new_rows:
                continue
            with open(paths[name], "a", encoding="utf-8") as fh:  # one cell at a time
                pd.DataFrame(new_rows).to_csv(fh, index=False, header=ci == 0,
                                              float_format="%.4g")
        rows, sel_rows = [], []
        print(f"[{ci + 1}/{len(cells)}] k={k} p={p} {design} actions={act}: "
              f"{time.perf_counter() - t0:.0f} s", flush=True)
    print("wrote " + " and ".join(map(str, paths.values())))


def issue_panel(rng: np.random.Generator) -> pd.DataFrame:
    """One data set of issue 10's first paragraph, in long format."""
    probs = random_chain(3, 2, rng)
    states, acts = simulate_panel(probs, 3, 2, 400, (12, 24), True, rng)
    arm, time_ = np.nonzero(~np.isnan(states))
    return pd.DataFrame({"id": arm, "week": time_, "state": states[arm, time_].astype(int),
                         "called": acts[arm, time_].astype(int)})


def issue_check(args: argparse.Namespace) -> None:
    """``markovtest --max-order 5 --cv 5 --format json`` on ``--reps`` first-paragraph panels."""
    import json
    import tempfile

    from markovtest.cli import main

    picks, p34 = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r, ss in enumerate(np.random.SeedSequence(2026).spawn(args.reps)):
            path = f"{tmp}/panel.csv"
            issue_panel(np.random.default_rng(ss)).to_csv(path, index=False)
            argv = [path, "--arm", "id", "--time", "week", "--state", "state", "--action",
                    "called", "--max-order", "5", "--cv", "5", "--format", "json",
                    "--seed", str(r)]
            buf = io.StringIO()
            with redirect_stdout(buf):
                status = main(argv)
            assert status == 0
            doc = json.loads(buf.getvalue())
            picks.append(doc["selected"])
            row4 = next(t for t in doc["table"] if t["order"] == 4)
            p34.append(row4.get("pvalue", row4["p_g2"]))
    sel = pd.DataFrame(picks)
    print(f"markovtest --max-order 5 --cv 5 on {args.reps} panels (order-2 chain, 3 symbols, "
          "400 arms x 12-24 steps, unrelated 0/1 action column):")
    print("share selecting order 2:", {c: round(float((sel[c] == 2).mean()), 3) for c in sel})
    print("share with the default test of 3 vs 4 rejecting at 5 %:",
          round(float(np.mean(np.asarray(p34) <= LEVEL)), 3))


def causes(args: argparse.Namespace) -> None:
    """Why the tests of today's code fail on first-paragraph panels: one row per test.

    Mean G², X² and df (observed and full), the share of expected counts below 5, and the
    rejection rate at 5 % of G² and X² with either df, today's bootstrap (the unsmoothed
    fitted chain) and the smoothed one (B = ``--n-boot``), and the conditional test.
    """
    from markovtest.counts import count, encode

    rows, sel_rows = [], []
    for act in (False, True):
        for r, ss in enumerate(np.random.SeedSequence([2026, int(act)]).spawn(args.reps)):
            rng = np.random.default_rng(ss)
            states, acts = simulate_panel(random_chain(3, 2, rng), 3, 2, 400, (12, 24), act,
                                          rng)
            enc = encode(states, acts)
            for h in (2, 3, 4):
                high = count(enc, h + 1, h + 1)
                obs, full = mo.nested_statistics(high, "observed"), mo.nested_statistics(
                    high, "full")
                row = {"actions": act, "test": f"{h} vs {h + 1}", "g2": obs.g2, "x2": obs.x2,
                       "df_observed": obs.df, "df_full": full.df,
                       "share_expected_below_5": obs.small_expected,
                       "reject_g2_observed_df": mo.chi2_sf(obs.g2, obs.df) <= LEVEL,
                       "reject_x2_observed_df": mo.chi2_sf(obs.x2, obs.df) <= LEVEL,
                       "reject_g2_full_df": mo.chi2_sf(obs.g2, full.df) <= LEVEL}
                for name in ("bootstrap:before", "bootstrap", "conditional"):
                    got = _pvalue(states, acts, h, name, args.n_boot, r)
                    row[f"reject_{name.replace(':', '_')}"] = got[0] <= LEVEL
                rows.append(row)
            picks = run_selection(states, acts, 5, args.n_boot, r, cv=None)
            sel_rows.append({"actions": act, **{c: v == 2 for c, v in picks.items()},
                             "test before picks 5": picks["test before"] == 5})
    sel = pd.DataFrame(sel_rows).groupby("actions").mean().reset_index()
    path = RESULTS / "calibration_causes_selection.csv"
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(f"# python benchmarks/calibration.py --causes --reps {args.reps} --n-boot "
                 f"{args.n_boot}: share of first-paragraph panels on which each criterion of "
                 "select_order(max_order=5) selects order 2\n")
        sel.to_csv(fh, index=False, float_format="%.4g")
    print(sel.round(3).to_string(index=False))
    df = pd.DataFrame(rows).groupby(["actions", "test"], sort=False).mean().reset_index()
    path = RESULTS / "calibration_causes.csv"
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(f"# python benchmarks/calibration.py --causes --reps {args.reps} --n-boot "
                 f"{args.n_boot}: first-paragraph panels (order-2 chain, 3 symbols, 400 arms "
                 "x 12-24 steps), means over panels; reject at p <= 0.05\n")
        df.to_csv(fh, index=False, float_format="%.4g")
    print(df.round(3).to_string(index=False))
    print(f"wrote {path}")


def _pct(rate: float, n: int, check: bool = True) -> str:
    """A rejection rate in %, with ``!`` when outside the binomial 95 % band around 5 %."""
    if n == 0 or rate != rate:
        return "-"
    lo, hi = stats.binom.interval(0.95, n, LEVEL)
    flag = " !" if check and not lo / n <= rate <= hi / n else ""
    return f"{100 * rate:.1f}{flag}"


def tables(label: str) -> None:
    """The docs' tables (plain CSV, read by the page's csv-table directives)."""
    keys = ["design", "actions", "k", "true_order"]

    def cells_in_order(df: pd.DataFrame) -> pd.DataFrame:  # sparse panels first
        rank = df["design"].map({"sparse": 0, "dense": 1})
        return df.assign(_rank=rank).sort_values(["_rank", *keys[1:]], kind="stable").drop(
            columns="_rank")

    t = cells_in_order(pd.read_csv(RESULTS / f"calibration_tests_{label}.csv", comment="#"))
    sel = cells_in_order(pd.read_csv(RESULTS / f"calibration_selection_{label}.csv",
                                     comment="#"))
    cv_path = RESULTS / f"calibration_selection_cv_{label}.csv"
    if cv_path.exists():  # --cv-only: every cv rule on the same panels and folds
        cv = pd.read_csv(cv_path, comment="#")
        sel = cells_in_order(pd.concat([sel[~sel["criterion"].isin(cv["criterion"])], cv]))
    names = {"design": "panel", "actions": "actions", "k": "k", "true_order": "order"}

    def wide(df, kind, cols, unwarned=()):
        out = []
        for key, g in df[df["test"] == kind].groupby(keys, sort=False):
            row = {names[c]: v for c, v in zip(keys, key, strict=True)}
            row["actions"] = "yes" if row["actions"] else "no"
            by = g.set_index("method")
            for col, (m, quiet) in cols.items():
                if m not in by.index:
                    row[col] = "-"
                    continue
                r = by.loc[m]
                if quiet:
                    row[col] = _pct(r["reject_unwarned"], int(r["n_unwarned"]))
                else:
                    row[col] = _pct(r["reject"], int(r["n_panels"]), kind.startswith("size"))
            for col, m in unwarned:
                row[col] = f"{100 * by.loc[m, 'warned']:.0f}" if m in by.index else "-"
            out.append(row)
        return pd.DataFrame(out)

    before = wide(t, "size", {"G2": ("g2", False), "X2": ("pearson", False),
                              "bootstrap": ("bootstrap before", False)})
    after = wide(t, "size", {"auto (default)": ("auto", False),
                             "conditional": ("conditional", False),
                             "G2 unwarned": ("g2", True), "X2 unwarned": ("pearson", True),
                             "bootstrap unwarned": ("bootstrap", True),
                             "bootstrap all": ("bootstrap", False)},
                 unwarned=[("% warned (G2)", "g2")])
    power = wide(t, "power", {"auto (default)": ("auto", False),
                              "conditional": ("conditional", False), "G2": ("g2", False),
                              "X2": ("pearson", False)})
    high_before = wide(t, "size high", {"G2": ("g2", False), "X2": ("pearson", False),
                                        "bootstrap": ("bootstrap before", False)})
    high_after = wide(t, "size high", {"auto (default)": ("auto", False),
                                       "conditional": ("conditional", False),
                                       "G2 unwarned": ("g2", True),
                                       "X2 unwarned": ("pearson", True),
                                       "bootstrap unwarned": ("bootstrap", True),
                                       "bootstrap all": ("bootstrap", False)},
                      unwarned=[("% warned (G2)", "g2")])
    out = {"size_before": before, "size_after": after, "power": power,
           "size_high_before": high_before, "size_high_after": high_after}
    big = [RESULTS / f"calibration_tests_t1000{part}.csv" for part in ("", "_high")]
    if all(p.exists() for p in big):  # every cell again on 1,000 panels (the first 200 shared)
        t1 = cells_in_order(pd.concat([pd.read_csv(p, comment="#") for p in big]))
        cols = {"auto (default)": ("auto", False), "conditional": ("conditional", False),
                "G2 unwarned": ("g2", True), "X2 unwarned": ("pearson", True),
                "G2 all": ("g2", False), "X2 all": ("pearson", False)}
        out["size_1000"] = wide(t1, "size", cols, unwarned=[("% warned (G2)", "g2")])
        out["size_high_1000"] = wide(t1, "size high", cols,
                                     unwarned=[("% warned (G2)", "g2")])
        out["power_1000"] = wide(t1, "power", {"auto (default)": ("auto", False),
                                              "conditional": ("conditional", False),
                                              "G2": ("g2", False), "X2": ("pearson", False)})
    for crit_set, name in (({"aic": "AIC", "bic": "BIC", "test before": "test", "cv": "CV"},
                            "selection_before"),
                           ({"aic": "AIC", "bic": "BIC", "test sqrt_n": "test (default)",
                             "test 0.05": "test at 0.05", "test forward": "forward",
                             "cv 1se": "CV (default)", "cv": "CV max"}, "selection_after"),
                           ({"bic": "BIC", "cv": "max (before)", "cv 1se": "1se (default)",
                             "cv 1se fold": "1se, SE over folds",
                             "cv 1se unpaired": "1se, unpaired SE"}, "selection_cv"),
                           ({"bic": "BIC", "test 0.05": "0.05", "test 0.01": "0.01",
                             "test bonferroni": "0.05 / 4", "test sqrt_n": "sqrt_n",
                             "test 0.05+next": "0.05, +next", "test sqrt_n+next":
                             "sqrt_n, +next"}, "selection_rules")):
        rows = []
        for key, g in sel.groupby(keys, sort=False):
            row = {names[c]: v for c, v in zip(keys, key, strict=True)}
            row["actions"] = "yes" if row["actions"] else "no"
            by = g.set_index("criterion")
            for c, col in crit_set.items():
                row[col] = f"{100 * by.loc[c, 'correct']:.1f}" if c in by.index else "-"
            rows.append(row)
        out[name] = pd.DataFrame(rows)
    if (RESULTS / "calibration_causes.csv").exists():
        c = pd.read_csv(RESULTS / "calibration_causes.csv", comment="#")
        out["causes"] = pd.DataFrame({
            "actions": np.where(c["actions"], "yes", "no"), "test": c["test"],
            "mean G2": c["g2"].round(1), "mean X2": c["x2"].round(1),
            "df observed": c["df_observed"].round(1), "df full": c["df_full"].round(0),
            "% E < 5": (100 * c["share_expected_below_5"]).round(0),
            "G2 (obs. df)": (100 * c["reject_g2_observed_df"]).round(1),
            "X2 (obs. df)": (100 * c["reject_x2_observed_df"]).round(1),
            "G2 (full df)": (100 * c["reject_g2_full_df"]).round(1),
            "bootstrap today": (100 * c["reject_bootstrap_before"]).round(1),
            "bootstrap smoothed": (100 * c["reject_bootstrap"]).round(1),
            "conditional": (100 * c["reject_conditional"]).round(1),
        })
        c = pd.read_csv(RESULTS / "calibration_causes_selection.csv", comment="#")
        out["causes_selection"] = pd.DataFrame({
            "actions": np.where(c["actions"], "yes", "no"),
            **{col: (100 * c[key]).round(0) for col, key in (
                ("AIC", "aic"), ("BIC", "bic"), ("test, today's rule", "test before"),
                ("today's rule picks 5", "test before picks 5"),
                ("test, forward", "test forward"), ("test at 0.05 (first round)", "test"))},
        })
    reruns = sorted(RESULTS.glob("calibration_tests_rerun_*.csv"))
    if reruns:
        out["rerun"] = rerun_table(t, pd.concat([pd.read_csv(f, comment="#") for f in reruns]))
    for name, df in out.items():
        path = RESULTS / f"calibration_table_{name}.csv"
        df.to_csv(path, index=False)
        print(f"wrote {path}")


def rerun_table(first: pd.DataFrame, again: pd.DataFrame) -> pd.DataFrame:
    """Rejection rates (%) of the cells re-run on fresh panels, beside the first study's."""
    keys = ["design", "actions", "k", "true_order", "test", "h"]
    rows = []
    again = again.assign(rejections=again["reject"] * again["n_panels"])
    again = again.groupby(keys + ["method"], sort=False, as_index=False)[
        ["rejections", "n_panels"]].sum()   # a cell re-run twice: the runs pooled
    again["reject"] = again["rejections"] / again["n_panels"]
    for key, g in again.groupby(keys, sort=False):
        f = first.set_index(keys + ["method"])
        row = {"panel": key[0], "actions": "yes" if key[1] else "no", "k": key[2],
               "order": key[3], "test": f"{key[5]} vs {key[5] + 1}"}
        for m in ("auto", "conditional"):
            r = f.loc[(*key, m)] if (*key, m) in f.index else None
            row[f"{m}, 200 panels"] = "-" if r is None else _pct(r["reject"],
                                                                  int(r["n_panels"]))
        by = g.set_index("method")
        for m, col in (("auto", "auto"), ("conditional", "conditional"), ("g2", "G2"),
                       ("pearson", "X2")):
            row[f"{col}, re-run"] = _pct(by.loc[m, "reject"], int(by.loc[m, "n_panels"]))
        row["fresh panels"] = int(by["n_panels"].iloc[0])
        rows.append(row)
    return pd.DataFrame(rows)


def merge(label: str, parts: list[str]) -> None:
    """Concatenate partial runs (e.g. one per design, run in parallel) into one label."""
    for name in ("tests", "selection"):
        paths = [RESULTS / f"calibration_{name}_{part}.csv" for part in parts]
        paths = [p for p in paths if p.exists()]   # a selection-only run keeps no tests file
        headers = [line for p in paths for line in p.read_text(encoding="utf-8").splitlines(True)
                   if line.startswith("#")]
        cell = ["design", "actions", "k", "true_order"]
        # a later part replaces the earlier rows of a (cell, test, method) in the tests, of
        # a whole cell in the selection (every criterion is computed in one run)
        key = cell + ["test", "h", "method"] if name == "tests" else cell
        df = pd.DataFrame()
        for path in paths:
            try:
                part = pd.read_csv(path, comment="#")
            except pd.errors.EmptyDataError:  # --high-null runs select nothing
                continue
            if len(df):
                seen = df.set_index(key).index.isin(part.set_index(key).index)
                df = df[~seen]
            df = pd.concat([df, part], ignore_index=True)
        out = RESULTS / f"calibration_{name}_{label}.csv"
        with open(out, "w", encoding="utf-8") as fh:
            fh.writelines(headers)
            df.to_csv(fh, index=False, float_format="%.4g")
        for p in paths:
            if p != out:
                p.unlink()
        print(f"wrote {out}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--label", default="after")
    p.add_argument("--reps", type=int, default=200)
    p.add_argument("--n-boot", type=int, default=99)
    p.add_argument("--max-order", type=int, default=4)
    p.add_argument("--boot-k", type=int, nargs="+", default=[3],
                   help="run the (costly) bootstrap only on cells with these k")
    p.add_argument("--n-boot-select", type=int, default=99,
                   help="Monte-Carlo replicates of select_order's conditional tests")
    p.add_argument("--k", type=int, nargs="+", default=[2, 3, 4])
    p.add_argument("--orders", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--designs", nargs="+", default=list(DESIGNS), choices=list(DESIGNS))
    p.add_argument("--actions", choices=["both", "no", "yes"], default="both",
                   help="panels without an action column, with one, or both")
    p.add_argument("--high-null", type=int, metavar="H",
                   help="instead: size of the test of order H against H+1 (true order < H), "
                        "the sparse end of select_order's range; no selection")
    p.add_argument("--seed-base", type=int, metavar="S",
                   help="fresh panels: prepend S to every cell's seed entropy")
    p.add_argument("--methods", nargs="+", metavar="M",
                   help="run only these methods (g2 pearson bootstrap 'bootstrap:before' "
                        "conditional auto)")
    p.add_argument("--no-power", action="store_true", help="size only")
    p.add_argument("--no-selection", action="store_true", help="tests only")
    p.add_argument("--no-tests", action="store_true", help="selection only")
    p.add_argument("--cv-only", action="store_true",
                   help="selection by the held-out likelihood only, under each cv_rule "
                        "(the same panels and folds as the full selection)")
    p.add_argument("--issue-check", action="store_true")
    p.add_argument("--tables", action="store_true",
                   help="write the docs' tables from the results of --label")
    p.add_argument("--causes", action="store_true",
                   help="measure the causes of today's miscalibration (first-paragraph panels)")
    p.add_argument("--merge", nargs="+", metavar="PART",
                   help="concatenate the files of labels PART... into those of --label")
    args = p.parse_args()
    if args.merge:
        merge(args.label, args.merge)
    elif args.causes:
        causes(args)
    elif args.tables:
        tables(args.label)
    else:
        issue_check(args) if args.issue_check else study(args)


if __name__ == "__main__":
    main()
