"""A scenario as every command reads it: the config file's own rules (``codegen.config``) and
the design's rules that need the derivation (z(0) inside its barrier).

``codegen.config`` imports nothing of codegen; this module adds what needs
``codegen.backstepping``, so that the imports run one way.
"""

from __future__ import annotations

import math
from pathlib import Path

from codegen import config
from codegen.backstepping import initial_errors
from codegen.config import Config


def barrier_errors(cfg: Config) -> list[str]:
    """z(0) must lie inside its barrier (log BLF only). Checked whenever the values it needs
    are usable, even when other rules failed."""
    ct, pl, x0 = cfg.controller, cfg.plant, cfg.initial.x
    if not (
        ct.barrier == "log"
        and all(v > 0 for v in ct.kb + ct.c + ct.sigma)
        and all(math.isfinite(v) for v in x0 + cfg.initial.W1 + cfg.initial.W2)
        and all(getattr(pl, k) > 0 for k in ("J", "Dm", "kt", "beta_e", "Vt", "Ps"))
        and abs(x0[2]) < pl.x3_of_supply
    ):
        return []
    z0 = initial_errors(cfg)
    return [
        f"initial.x: z{i + 1}(0) = {z0[i]!r} is outside its barrier: "
        f"|z{i + 1}(0)| must be < kb{i + 1} = controller.kb[{i}] = {ct.kb[i]!r}"
        for i in range(3)
        if not abs(z0[i]) < ct.kb[i]
    ]


RULES = (barrier_errors,)


def load(path: str | Path) -> Config:
    """Read and validate a scenario file (:func:`codegen.config.load` plus :data:`RULES`)."""
    return config.load(path, rules=RULES)


def from_dict(raw: dict, name: str = "config", source: str = "<dict>") -> Config:
    """Validate an already-parsed TOML document (see :func:`load`)."""
    return config.from_dict(raw, name=name, source=source, rules=RULES)
