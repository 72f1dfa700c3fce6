"""Seeded random operating points inside the barriers, for back-to-back kernel comparisons."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.config import Config
from verify import reference
from verify.tolerances import BARRIER_FILL


@dataclass(frozen=True)
class Points:
    x: np.ndarray  # (N, 3)
    yd: np.ndarray  # (N, 4)
    W1: np.ndarray  # (N, r1)
    W2: np.ndarray  # (N, r2)

    def __len__(self) -> int:
        return len(self.x)


def sample(cfg: Config, n: int, seed: int, barrier: str = "log") -> Points:
    """``n`` points with |z_i| < BARRIER_FILL kb_i and the load pressure below 95 % of supply.

    Built backwards from the errors: y_d at a random time in the scenario, z drawn uniformly
    inside the barriers, then x1 = y_d + z1, x2 = alpha1 + z2, x3 = alpha2 + z3 (alpha from the
    independent reference). Weights are drawn around the initial ones with a spread of 10.
    """
    rng = np.random.default_rng(seed)
    kb = np.asarray(cfg.controller.kb)
    x3_max = 0.95 * cfg.plant.x3_of_supply
    chunks, have = [], 0
    while have < n:
        m = 2 * (n - have) + 16
        t = rng.uniform(0.0, cfg.simulation.duration, m)
        yd = reference.reference_signal(cfg, t)
        z = rng.uniform(-BARRIER_FILL, BARRIER_FILL, (m, 3)) * kb
        W1 = np.asarray(cfg.initial.W1) + rng.normal(0, 10, (m, len(cfg.rbf1.centres)))
        W2 = np.asarray(cfg.initial.W2) + rng.normal(0, 10, (m, len(cfg.rbf2.centres)))
        x = np.zeros((m, 3))
        x[:, 0] = yd[:, 0] + z[:, 0]
        x[:, 1] = reference.controller(cfg, x, yd, W1, W2, barrier)["alpha1"] + z[:, 1]
        x[:, 2] = reference.controller(cfg, x, yd, W1, W2, barrier)["alpha2"] + z[:, 2]
        keep = np.abs(x[:, 2]) < x3_max
        chunks.append((x[keep], yd[keep], W1[keep], W2[keep]))
        have += int(keep.sum())
    x, yd, W1, W2 = (np.concatenate(c)[:n] for c in zip(*chunks, strict=True))
    return Points(x, yd, W1, W2)
