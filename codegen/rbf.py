"""Gaussian RBF bases of the paper's two networks, (10)-(11) with the layouts of (46)-(47)."""

from __future__ import annotations

import casadi as ca

from codegen.config import Rbf1, Rbf2


def basis1(x2: ca.SX, layout: Rbf1) -> ca.SX:
    """S1(x2), shape (r1, 1): s_j = exp(-(x2 - o_j)^2 / width^2)."""
    inv_sq = 1.0 / layout.width**2  # folded here so the kernel multiplies instead of dividing
    return ca.vertcat(*[ca.exp(-((x2 - o) ** 2) * inv_sq) for o in layout.centres])


def basis2(x2: ca.SX, x3: ca.SX, layout: Rbf2) -> ca.SX:
    """S2(x2, x3), shape (r2, 1): a product of one Gaussian per input, widths per input.

    Per-input widths are needed because x2 [rad/s] and x3 [rad/s^2] differ by three orders of
    magnitude; (47) uses one width for both.
    """
    inv2, inv3 = (1.0 / w**2 for w in layout.widths)
    return ca.vertcat(
        *[ca.exp(-((x2 - o2) ** 2) * inv2 - (x3 - o3) ** 2 * inv3) for o2, o3 in layout.centres]
    )
