"""A run judged against its constraints, and the config variants the runs are made under.

The bounds are the state bounds |x_i| < kc_i (over every RK4 step, between samples too) and the
barriers |z_i| < kb_i; a run keeps every constraint when all of them hold and the controller
reported no fault.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from codegen.config import Config
from verify.reference import controller as reference_controller
from verify.reference import reference_signal
from verify.simulate import Trajectory

PLANT_STEP = 1e-5  # [s] the longest RK4 step of the plant in every run, whatever Ts


def with_controller(cfg: Config, **changes) -> Config:
    """The config with these fields of ``[controller]`` replaced."""
    return dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, **changes))


def with_implementation(cfg: Config, **changes) -> Config:
    """The config with these fields of ``[implementation]`` replaced."""
    return dataclasses.replace(
        cfg, implementation=dataclasses.replace(cfg.implementation, **changes)
    )


def with_plant_step(cfg: Config) -> Config:
    """The config with the fewest substeps that keep the plant's RK4 step <= PLANT_STEP."""
    sub = max(1, math.ceil(cfg.controller.Ts / PLANT_STEP * (1 - 1e-9)))
    return dataclasses.replace(cfg, simulation=dataclasses.replace(cfg.simulation, substeps=sub))


def bound_ratios(cfg: Config, tr: Trajectory, until_fault: bool = False):
    """max|x_i|/kc_i (over every RK4 step) and max|z_i|/kb_i, each (3,); with ``until_fault``
    over the samples up to the first fault status only (if there is one)."""
    bad = np.nonzero(tr.status < 0)[0]
    with np.errstate(invalid="ignore"):
        if until_fault and len(bad):
            upto = bad[0] + 1
            return (
                np.abs(tr.x[:upto]).max(axis=0) / np.asarray(cfg.kc),
                np.abs(tr.z[:upto]).max(axis=0) / np.asarray(cfg.controller.kb),
            )
        return tr.ratios(cfg.kc, cfg.controller.kb)


def constraints_held(cfg: Config, tr: Trajectory, until_fault: bool = False) -> tuple[bool, float]:
    """(every bound held and no fault, smallest margin 1 - ratio over x and z).

    The margin is that of the bounds themselves, also for a run with a fault status: over the
    whole run (after a fault the controller puts out 0 V, and those samples count too), or
    with ``until_fault`` over the samples up to the first fault only (what the law did before
    a real drive would stop). -inf if a state diverged.
    """
    rx, rz = bound_ratios(cfg, tr, until_fault)
    if np.isnan(rx).any():  # a NaN state: its z are 0 (undefined), so look at x
        return False, -math.inf
    margin = float(1 - max(rx.max(), rz.max()))
    return bool(tr.faults == 0 and margin > 0), margin


def initial_state(cfg: Config, z_fraction) -> np.ndarray:
    """x(0) whose errors are z_i(0) = z_fraction_i * kb_i at y_d(0) and the initial weights
    (x1 = y_d + z1, x2 = alpha1 + z2, x3 = alpha2 + z3); None if some |x_i(0)| >= kc_i."""
    yd = np.asarray(reference_signal(cfg, 0.0), dtype=float)
    kb, kc = np.asarray(cfg.controller.kb), np.asarray(cfg.kc)
    W1, W2 = cfg.initial.W1, cfg.initial.W2
    z = np.asarray(z_fraction, dtype=float) * kb
    x1 = yd[0] + z[0]
    a1 = float(reference_controller(cfg, [x1, 0.0, 0.0], yd, W1, W2)["alpha1"])
    x2 = a1 + z[1]
    a2 = float(reference_controller(cfg, [x1, x2, 0.0], yd, W1, W2)["alpha2"])
    x = np.array([x1, x2, a2 + z[2]])
    return x if np.all(np.abs(x) < kc) else None
