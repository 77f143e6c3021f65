"""Literal, one-arm-at-a-time versions of the algorithms: the tests' oracles."""

import numpy as np


def algorithm1(model, panel, threshold, H):
    """Algorithm 1 of the paper, literally: one arm at a time, one forecast at a time."""
    h = model.layout_.history
    feats = model.layout_.features
    out = []
    for i in range(panel.n_arms):
        t = int(np.flatnonzero(~np.isnan(panel.states[i]))[-1])
        base_s = list(panel.states[i, : t + 1])
        base_a = list(panel.actions[i, :t].astype(float))

        def M(states, actions, a, step, i=i):
            row = [states[-1 - k] for k in range(h)]
            if model.layout_.action_history:
                row += [actions[-1 - k] for k in range(h - 1)]
            row.append(a)
            row += [float(panel.features[f].iloc[i]) for f in feats]
            if model.layout_.step_index:
                row.append(step)
            return float(model.predict_next([row])[0])

        counts = []
        for first in (1, 0):
            a, n, states, actions = first, 1, list(base_s), list(base_a)
            s_next = M(states, actions, a, t)
            while s_next >= threshold and n <= H:
                actions.append(a)
                states.append(s_next)
                a, n = 0, n + 1
                s_next = M(states, actions, a, t + n - 1)
            counts.append(n)
        out.append(counts)
    u, v = np.array(out).T
    return u, v


def replay_loop(truth, schedule, model, start, method, with_modelled=False):
    """Method 1 / 2 one arm at a time: ``schedule[t]`` is the set of arm rows acted on at t.

    A gap in the record of an arm that follows it (a missing next state, or a missing
    recorded action: the record does not say what was done) is filled by the model under
    the policy's action; a missing recorded action is never a deviation.
    """
    h = model.layout_.history
    n, T = truth.states.shape
    out_s = np.full((n, T), np.nan)
    out_dev = np.full(n, -1)
    out_mod = np.zeros((n, T), dtype=bool)
    for i in range(n):
        s = list(truth.states[i, :start])
        a = [float(x) for x in truth.actions[i, : start - 1]]
        deviated = False
        for t in range(start - 1, T - 1):
            act = 1.0 if i in schedule[t] else 0.0
            recorded = truth.actions[i, t]
            if not deviated and recorded >= 0 and act != recorded:
                deviated = True
                out_dev[i] = t
            if deviated or recorded < 0 or np.isnan(truth.states[i, t + 1]):
                row = [s[-1 - k] for k in range(h)] + [a[-1 - k] for k in range(h - 1)] + [act]
                s.append(float(model.predict_next([row])[0]))
                out_mod[i, t + 1] = True
            else:
                s.append(float(truth.states[i, t + 1]))
            a.append(act)
            if method == 2 and deviated:
                break
        out_s[i, : len(s)] = s
    if with_modelled:
        return out_s, out_dev, out_mod
    return out_s, out_dev


def plan_rollouts(model, panel, plans, threshold, H):
    """Every plan's values one arm at a time, one forecast at a time: (passage, engaged).

    ``plans`` is a list of action sequences of length ``H``; passage is the step of the
    first forecast below the threshold (``H + 1`` if none), engaged the number of the ``H``
    forecasts at or above it.
    """
    h = model.layout_.history
    feats = model.layout_.features
    passage = np.zeros((panel.n_arms, len(plans)), dtype=int)
    engaged = np.zeros_like(passage)
    for i in range(panel.n_arms):
        t = int(np.flatnonzero(~np.isnan(panel.states[i]))[-1])
        for p, acts in enumerate(plans):
            states = list(panel.states[i, : t + 1])
            actions = list(panel.actions[i, :t].astype(float))
            first = H + 1
            for j in range(H):
                row = [states[-1 - k] for k in range(h)]
                if model.layout_.action_history:
                    row += [actions[-1 - k] for k in range(h - 1)]
                row.append(float(acts[j]))
                row += [float(panel.features[f].iloc[i]) for f in feats]
                if model.layout_.step_index:
                    row.append(t + j)
                s = float(model.predict_next([row])[0])
                if s < threshold and first == H + 1:
                    first = j + 1
                engaged[i, p] += s >= threshold
                states.append(s)
                actions.append(float(acts[j]))
            passage[i, p] = first
    return passage, engaged
