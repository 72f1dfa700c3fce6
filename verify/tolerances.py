"""Every numerical tolerance of the verification, in one place, each with the reason for its size.

Errors are measured normwise per quantity: for each column (u, each z_i, each weight rate),
max_k |a_k - b_k| / max_k |b_k| over all sampled points, and the largest over columns. A value
that crosses zero does not turn a tiny absolute difference into a huge relative one, while each
quantity is judged against the size it really takes (z1 ~ 1e-2 is not measured against
z3 ~ 1e3).
"""

from __future__ import annotations

import numpy as np

# C (double) vs the CasADi Function. The printed kernel performs CasADi's own instruction list
# in CasADi's order, except that a value dividing more than once is inverted once and
# multiplied (codegen.cprint, share_reciprocals: one more rounding per such term); otherwise
# only libm's exp/sqrt (last-bit differences) and the compiler separate them. A few ulps,
# amplified by the cancellation in z3 = x3 - alpha2 (`make verify` prints the measured value).
C_VS_CASADI = 1e-14

# C (double) vs the SymPy-derived numpy reference. Same mathematics, different formulas: the
# rounding of two different evaluation orders is amplified by cancellation (z3 = x3 - alpha2,
# both ~1e3 rad/s^2) and by 1/(kb^2 - z^2) near the barrier (points go to 0.95 kb, a factor
# ~10). `make verify` measures it (below 1e-15 with gcc 12 and glibc); the bound leaves three
# orders of magnitude for other compilers and libms.
C_VS_REFERENCE = 1e-12

# Float build vs double build. float's unit roundoff is 6e-8; the same amplification as above
# (cancellation in z3 = x3 - alpha2, and barrier terms at 0.95 kb) takes it to the 1e-5 range
# normwise (`make verify` prints the measured value); the bound allows another factor 10.
F32_VS_DOUBLE = 1e-4

# dV/dt against the derivation's exact prediction (codegen.lyapunov), relative to max|dV/dt|:
# rounding of one double evaluation, measured below 1e-15 (`make verify`). Kept tight because
# max|dV/dt| is dominated by the |W - W*|^2 terms: a 1 % error in c3 moves the residual by only
# ~2e-12 of it (tests/test_report.py).
LYAPUNOV_IDENTITY = 1e-13

# The generated C plant and reference y_d against the numpy ones of verify.reference: same
# formulas, different evaluation order; relative, with an absolute floor for values near 0.
PLANT_RTOL, PLANT_ATOL = 1e-12, 1e-9
REFERENCE_RTOL, REFERENCE_ATOL = 1e-13, 1e-15

# The barrier check of each constrained build is conservative by the build's rounding: it
# refuses |z_i| >= kb_i - m_i G_i, G_i = prod_{j<i} (1 - z_j^2 / kb_j^2)^-2, m_i = s_i kb_i of
# the config's kb_i (absolute: a kb_i lowered at run time keeps it). s_i is derived
# at generate time (codegen/rounding.py): a first-order rounding bound E_i of z_i (each
# operation of CasADi's instruction list rounded at most twice, u = 2^-24 in float, 2^-53 in
# double; libm within glibc's ulp bounds; the kernel constants within 8 u; O(u^2)
# neglected), the largest E_i / (kb_i G_i) over up to 10,000 (at least 1,000) seeded points of
# the set it is sampled from (weights W0 + N(0, 10), the config's parameters), times 2, plus
# 4 u for the check's own rounding. G_i carries the growth of E_i near earlier barriers
# (E_i / kb_i alone has a heavy tail: its largest value grew with the sample; over G_i its
# largest is within 1.5x of its 99th percentile). A sampled supremum, not a proof. It is no
# tolerance of a comparison: `make verify` (verify/float_margin.py)
# counts, near the barriers, OK where the exact |z_i| >= kb_i (must be 0) and float rounding of
# z beyond m_i G_i (the premise; must be 0), and reports the points the margin refuses.

# Sampled points stay this far inside each barrier: |z_i| <= BARRIER_FILL * kb_i.
BARRIER_FILL = 0.95


def normwise_error(a, b) -> float:
    """Largest over columns of max|a - b| / max|b| (rows are points; a column of zeros in b
    counts its absolute difference)."""
    a = np.asarray(a, dtype=float).reshape(len(a), -1)
    b = np.asarray(b, dtype=float).reshape(len(b), -1)
    scale = np.max(np.abs(b), axis=0)
    diff = np.max(np.abs(a - b), axis=0)
    return float(np.max(np.where(scale > 0, diff / np.where(scale > 0, scale, 1), diff)))


# (37) and (42) along a trajectory: right side minus dV/dt must be >= -this * max|dV/dt|
# (rounding in two evaluations of large terms; V itself reaches ~1e13 here through |W*|).
LYAPUNOV_MARGIN = 1e-9

# scipy's DOP853 at rtol 1e-10 against our fixed-step RK4 (10 us) on the continuous closed loop,
# per state relative to its bound kc_i. RK4's local error at this step is ~1e-12 of the state;
# the loop's fast modes (c_i ~ 250/s and the barrier terms) can amplify the difference between
# the two integrators' rounding. `make verify` prints the measured value.
INTEGRATOR_CROSS_CHECK = 1e-6

# The paper check's re-derivation (verify/paper_check.py) evaluated from the graph's own
# signals against the graph: the same double arithmetic in another order; measured <= 4e-15.
VOCABULARY_VS_GRAPH = 1e-12

# The double build on a Cortex-M (soft double from libgcc, newlib's libm) against the host's
# double build on the same inputs, normwise over u and z. libgcc's soft double rounds exactly
# as IEEE hardware does; newlib's exp differs from glibc's in the last bit, and the adaptive
# weights carry such differences from step to step over the replay. Measured ~1e-15 or below
# (`make firmware`); the bound allows three orders of magnitude.
TARGET_DOUBLE_VS_HOST = 1e-12
