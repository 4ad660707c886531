"""Hunting-v1's observations and team reward written from their definitions in numpy."""

from __future__ import annotations

import math

import numpy as np

from usvhunt.envs import TeamReward
from usvhunt.laws.learned import FEATURE_HIGH, N_FEATURES


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def features_numpy(h, inv, slots, t, vs):
    """The policy features of every hunter (N, 18), written from the docstring in numpy."""
    n = h.shape[0]
    out = np.zeros((n, N_FEATURES))
    xp, yp, vpx, vpy = inv[0], inv[1], inv[3], inv[4]
    alpha_all = np.arctan2(yp - h[:, 1], xp - h[:, 0])
    l_all = np.hypot(xp - h[:, 0], yp - h[:, 1])
    for i in range(n):
        _x, _y, psi, u, v, r = h[i, :6]
        l_d, a0, rate = slots[i]
        e_l = l_all[i] - l_d
        e_a = wrap(alpha_all[i] - (a0 + rate * t))
        c, s = np.cos(psi), np.sin(psi)
        vx, vy = u * c - v * s, u * s + v * c
        beta = alpha_all[i] - psi
        w = np.array([vpx - vx, vpy - vy])
        rot = np.array([[c, s], [-s, c]])
        f = [e_l / l_d, np.tanh(e_l / 0.5), np.sin(e_a), np.cos(e_a), np.tanh(e_a / 0.2),
             np.sin(beta), np.cos(beta), *(rot @ w / vs), *(rot @ [vpx, vpy] / vs),
             u / vs, v / vs, r * l_d / vs]  # fmt: skip
        for j in ((i - 1) % n, (i + 1) % n):
            gap = wrap(alpha_all[j] - alpha_all[i] - 2 * np.pi * (j - i) / n)
            f += [(l_all[j] - l_d) / l_d, np.sin(gap)] if n > 1 else [0.0, 0.0]
        out[i] = np.clip(f, -FEATURE_HIGH, FEATURE_HIGH)
    return out


def team_error_numpy(signals, band, w: TeamReward):
    """The bounded team error log(1 + Q)/log(1 + Q_cap) of one sample."""
    q = (signals[:, 0] / band[0]) ** 2 + (signals[:, 1] / band[1]) ** 2
    return math.log1p(np.minimum(q, w.error_cap).max()) / math.log1p(w.error_cap)


def team_reward_numpy(signals, acts, prev, dt, band, w: TeamReward, last_error, scales=(20, 0.5)):
    """The team reward of one step, from the module docstring, by hand."""
    q = (signals[:, 0] / band[0]) ** 2 + (signals[:, 1] / band[1]) ** 2
    q = np.minimum(q, w.error_cap)
    error = math.log1p(q.max()) / math.log1p(w.error_cap)
    inside = bool(
        np.all(np.abs(signals[:, 0]) < band[0]) and np.all(np.abs(signals[:, 1]) < band[1])
    )
    effort = np.minimum((signals[:, 5] / scales[0]) ** 2 + (signals[:, 6] / scales[1]) ** 2, 2.0)
    rate = ((acts - prev) ** 2).sum(axis=1).mean()
    per_second = -w.error * error + w.bonus * inside - w.effort * effort.mean()
    return dt * per_second - w.action_rate * rate + w.progress * (last_error - error)
