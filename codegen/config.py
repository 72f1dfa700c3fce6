"""Scenario configuration: TOML file -> frozen, validated dataclasses.

Every value inside is SI with angles in radians; degrees appear only in the TOML comments.
Validation collects *every* violated rule before raising, so a user fixing a config sees the
whole list at once; each message names the field, the value and the rule.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import re
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

# log: the paper's BLF; quadratic: its comparison V = z^2/2; normalised: V = z^2/(2 kb^2), the
# quadratic with the barrier's scaling (an ablation: what the barrier adds beyond scaling)
BARRIERS = ("log", "quadratic", "normalised")


class ConfigError(ValueError):
    """A configuration broke one or more rules; ``reasons`` lists each one."""

    def __init__(self, source: str, reasons: list[str]):
        self.source = source
        self.reasons = list(reasons)
        if len(self.reasons) == 1:  # one line, as every other error of the command line
            super().__init__(f"{source}: {self.reasons[0]}")
            return
        lines = "\n".join(f"  - {r}" for r in self.reasons)
        super().__init__(f"{source}: {len(self.reasons)} problem(s):\n{lines}")


@dataclass(frozen=True)
class Friction:
    """True friction F(x2) = B*x2 + (Fc + (Fs-Fc)*exp(-(x2/vs)^2)) * tanh(x2/v_eps) [N m]."""

    coulomb: float  # Fc [N m]
    static: float  # Fs [N m]
    stribeck_velocity: float  # vs [rad/s]
    smoothing_velocity: float  # v_eps [rad/s], tanh smoothing of sign(x2)


@dataclass(frozen=True)
class Leakage:
    """True internal leakage Qt(PL) = Ct*PL*(1 + quadratic*(PL/Ps)^2) [m^3/s]."""

    quadratic: float  # dimensionless growth of leakage with pressure


@dataclass(frozen=True)
class Disturbance:
    """f(t) = torque_amplitude*sin(torque_omega*t) [N m]; Q(t) likewise [m^3/s]."""

    torque_amplitude: float
    torque_omega: float
    flow_amplitude: float
    flow_omega: float


@dataclass(frozen=True)
class Plant:
    """Table 1 of the paper plus the true nonlinearities the controller must learn."""

    J: float  # inertia [kg m^2]
    Dm: float  # radian displacement [m^3/rad]
    Ct: float  # linear leakage coefficient [m^3/s/Pa]
    kt: float  # valve gain [m^3/s/V/Pa^0.5]
    B: float  # viscous friction [N m s/rad]
    beta_e: float  # bulk modulus [Pa]
    Vt: float  # total control volume [m^3]
    Ps: float  # supply pressure [Pa]
    friction: Friction
    leakage: Leakage
    disturbance: Disturbance

    @property
    def x3_of_supply(self) -> float:
        """x3 = Dm*PL/J at PL = Ps [rad/s^2]: beyond it g(x3, u) in (9) is undefined."""
        return self.Dm * self.Ps / self.J


@dataclass(frozen=True)
class Controller:
    """Table 2 design parameters, barrier widths and sampling."""

    barrier: str  # "log" (the paper's BLF) or "quadratic" (its comparison controller)
    c: tuple[float, float, float]
    sigma: tuple[float, float]  # sigma_i itself; the law is dW/dt = sigma^-1 (...)
    tau: tuple[float, float]
    kb: tuple[float, float, float]  # barrier widths on z1, z2, z3
    Ts: float  # sample time [s]
    u_max: float  # valve voltage limit [V]; 0 means no saturation


@dataclass(frozen=True)
class Rbf1:
    """S1(x2): Gaussians exp(-(x2-o_j)^2/width^2), width = rho in (11)."""

    centres: tuple[float, ...]
    width: float


@dataclass(frozen=True)
class Rbf2:
    """S2(x2, x3): exp(-(x2-o_j)^2/w2^2) * exp(-(x3-q_j)^2/w3^2)."""

    centres: tuple[tuple[float, float], ...]
    widths: tuple[float, float]


@dataclass(frozen=True)
class ReferenceTerm:
    amplitude: float  # [rad]
    omega: float  # [rad/s]
    phase: float  # [rad]


@dataclass(frozen=True)
class Reference:
    """y_d(t) = sum_k amplitude_k * sin(omega_k t + phase_k)."""

    terms: tuple[ReferenceTerm, ...]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Sup-bounds A0..A3 on |y_d^(i)|: sum of |a_k| * omega_k^i."""
        return tuple(sum(abs(t.amplitude) * t.omega**i for t in self.terms) for i in range(4))


@dataclass(frozen=True)
class Initial:
    x: tuple[float, float, float]
    W1: tuple[float, ...]
    W2: tuple[float, ...]


@dataclass(frozen=True)
class Simulation:
    duration: float  # [s]
    substeps: int  # RK4 plant steps per controller sample


@dataclass(frozen=True)
class Implementation:
    """How the sampled controller meets the plant in a drive: what the simulations assume.

    The controller samples at t_k and its u_k reaches the valve at t_k + delay*Ts (u_{k-1} is
    held until then; with timing jitter, delay is a fraction of each sample's own length, so 1
    is "written at the next sampling instant"). It sees x1 quantised by an encoder and every
    state with additive Gaussian noise (seeded, so a run is reproducible).
    """

    delay: float  # computation delay as a fraction of Ts, in [0, 1]
    encoder_counts: int  # encoder counts per revolution (x1 read to 2 pi/counts); 0: exact
    noise_std: tuple[float, float, float]  # std dev of the noise on x1, x2, x3 (SI units)
    seed: int  # of the noise sequence

    @property
    def resolution(self) -> tuple[float, ...]:
        """Quantisation step of each measured state (0: none); the encoder reads x1."""
        encoder = 2 * math.pi / self.encoder_counts if self.encoder_counts else 0.0
        return (encoder, *(0.0 for _ in self.noise_std[1:]))

    @property
    def ideal(self) -> bool:
        """No delay, no quantisation, no noise: the controller of the paper's analysis."""
        return self.delay == 0 and self.encoder_counts == 0 and not any(self.noise_std)


IDEAL = Implementation(delay=0.0, encoder_counts=0, noise_std=(0.0, 0.0, 0.0), seed=0)


@dataclass(frozen=True)
class Config:
    name: str
    plant: Plant
    controller: Controller
    kc: tuple[float, float, float]  # state bounds |x_i| < kc_i
    rbf1: Rbf1
    rbf2: Rbf2
    reference: Reference
    initial: Initial
    simulation: Simulation
    implementation: Implementation

    def canonical_json(self) -> str:
        """Stable text of every value (not the file's name); its hash goes into the banner."""
        values = {k: v for k, v in asdict(self).items() if k != "name"}
        return json.dumps(values, sort_keys=True, separators=(",", ":"))

    def digest(self) -> str:
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()


# ---------------------------------------------------------------------------------------------
# Parsing: strict about unknown and missing fields, and about types.


SHOWN = 60  # characters of a value an error message repeats
MAX_FILE = 1_000_000  # bytes of a config: a longer one is no config a person wrote
MAX_UNKNOWN = 10  # unknown fields listed one by one; the rest are counted
MAX_NODES = 1000  # per network: beyond it the kernel's size and generation time explode


def shown(v: object, limit: int = SHOWN) -> str:
    """A value for an error message: repr'd (control characters and escape codes escaped, so
    it prints as one line of plain text) and shortened to ``limit`` characters."""
    r = repr(v)
    if len(r) <= limit:
        return r
    return f"{r[: limit - 24]}... ({len(r)} characters)"


def key_shown(key: object) -> str:
    """A field name for an error message: as written if it is a plain name, else shown."""
    if isinstance(key, str) and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,40}", key):
        return key
    return shown(key, 40)


class _Reader:
    """Pulls typed fields out of nested TOML tables, recording every problem."""

    def __init__(self) -> None:
        self.errors: list[str] = []
        self.suggested: set[str] = set()  # fields an unknown key was taken for (did you mean)

    def missing(self, full: str) -> None:
        """A required field is absent; said once: not again if a misspelt key named it."""
        if full not in self.suggested:
            self.errors.append(f"{full}: missing required field")

    def table(self, data: dict, path: str, allowed: set[str]) -> dict:
        if not isinstance(data, dict):
            self.errors.append(f"{path}: expected a table, got {type(data).__name__}")
            return {}
        unknown = sorted(set(data) - allowed, key=str)
        for key in unknown[:MAX_UNKNOWN]:
            near = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f"; did you mean {near[0]}?" if near else ""
            if near:
                self.suggested.add(f"{path}.{near[0]}" if path else near[0])
            self.errors.append(
                f"{path + '.' if path else ''}{key_shown(key)}: unknown field"
                f" (allowed: {', '.join(sorted(allowed))}){hint}"
            )
        if len(unknown) > MAX_UNKNOWN:
            self.errors.append(
                f"{path or 'the top level'}: {len(unknown) - MAX_UNKNOWN} more unknown fields"
            )
        return data

    def number(self, data: dict, path: str, key: str) -> float:
        full = f"{path}.{key}" if path else key
        if key not in data:
            self.missing(full)
            return math.nan
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.errors.append(f"{full} = {shown(v)}: must be a number")
            return math.nan
        try:
            v = float(v)
        except OverflowError:
            self.errors.append(f"{full} = {shown(data[key])}: too large for a double")
            return math.nan
        if not math.isfinite(v):
            self.errors.append(f"{full} = {v!r}: must be finite")
        return v

    def integer(self, data: dict, path: str, key: str) -> int:
        full = f"{path}.{key}"
        v = data.get(key)
        if key not in data:
            self.missing(full)
            return 1
        if isinstance(v, bool) or not isinstance(v, int):
            self.errors.append(f"{full} = {shown(v)}: must be an integer")
            return 1
        return v

    def string(self, data: dict, path: str, key: str, choices: tuple[str, ...]) -> str:
        full = f"{path}.{key}"
        v = data.get(key)
        if key not in data:
            self.missing(full)
            return choices[0]
        if v not in choices:
            self.errors.append(f"{full} = {shown(v)}: must be one of {', '.join(choices)}")
            return choices[0]
        return v

    def vector(self, data: dict, path: str, key: str, length: int | None) -> tuple[float, ...]:
        full = f"{path}.{key}"
        if key not in data:
            self.missing(full)
            return tuple([math.nan] * (length or 1))
        v = data[key]
        if not isinstance(v, list) or any(
            isinstance(e, bool) or not isinstance(e, (int, float)) for e in v
        ):
            self.errors.append(f"{full} = {shown(v)}: must be a list of numbers")
            return tuple([math.nan] * (length or 1))
        if length is not None and len(v) != length:
            self.errors.append(f"{full} = {shown(v)}: must have exactly {length} entries")
            return tuple([math.nan] * length)
        if length is None and not v:
            self.errors.append(f"{full}: must not be empty")
        try:
            out = tuple(float(e) for e in v)
        except OverflowError:
            self.errors.append(f"{full} = {shown(v)}: an entry is too large for a double")
            return tuple([math.nan] * (length or len(v)))
        if not all(math.isfinite(e) for e in out):
            self.errors.append(f"{full} = {shown(v)}: every entry must be finite")
        return out


# The config's tables, every one required.
SECTIONS = (
    "plant",
    "controller",
    "constraints",
    "rbf",
    "reference",
    "initial",
    "simulation",
    "implementation",
)


def _parse(raw: dict, rd: _Reader, name: str) -> Config:
    top = rd.table(raw, "", set(SECTIONS))
    for section in SECTIONS:
        if section not in top:
            rd.errors.append(f"{section}: missing required table")

    p = rd.table(
        top.get("plant", {}),
        "plant",
        {"J", "Dm", "Ct", "kt", "B", "beta_e", "Vt", "Ps", "friction", "leakage", "disturbance"},
    )
    fr = rd.table(
        p.get("friction", {}),
        "plant.friction",
        {"coulomb", "static", "stribeck_velocity", "smoothing_velocity"},
    )
    lk = rd.table(p.get("leakage", {}), "plant.leakage", {"quadratic"})
    di = rd.table(
        p.get("disturbance", {}),
        "plant.disturbance",
        {"torque_amplitude", "torque_omega", "flow_amplitude", "flow_omega"},
    )
    plant = Plant(
        **{k: rd.number(p, "plant", k) for k in ("J", "Dm", "Ct", "kt", "B", "beta_e", "Vt", "Ps")},
        friction=Friction(
            **{f.name: rd.number(fr, "plant.friction", f.name) for f in fields(Friction)}
        ),
        leakage=Leakage(quadratic=rd.number(lk, "plant.leakage", "quadratic")),
        disturbance=Disturbance(
            **{f.name: rd.number(di, "plant.disturbance", f.name) for f in fields(Disturbance)}
        ),
    )

    c = rd.table(
        top.get("controller", {}),
        "controller",
        {"barrier", "c", "sigma_inv", "tau", "kb", "Ts", "u_max"},
    )
    sigma_inv = rd.vector(c, "controller", "sigma_inv", 2)
    controller = Controller(
        barrier=rd.string(c, "controller", "barrier", BARRIERS),
        c=rd.vector(c, "controller", "c", 3),
        sigma=tuple(1.0 / s if s > 0 else math.nan for s in sigma_inv),
        tau=rd.vector(c, "controller", "tau", 2),
        kb=rd.vector(c, "controller", "kb", 3),
        Ts=rd.number(c, "controller", "Ts"),
        u_max=rd.number(c, "controller", "u_max"),
    )
    for i, s in enumerate(sigma_inv):
        if math.isnan(s):
            continue  # missing or malformed: said where it was read
        if not s > 0:
            rd.errors.append(f"controller.sigma_inv[{i}] = {s!r}: must be > 0")
        elif not math.isfinite(1.0 / s):
            rd.errors.append(
                f"controller.sigma_inv[{i}] = {s!r}: its inverse sigma = 1/{s!r} is not a finite"
                " double"
            )

    k = rd.table(top.get("constraints", {}), "constraints", {"kc"})
    kc = rd.vector(k, "constraints", "kc", 3)

    r = rd.table(top.get("rbf", {}), "rbf", {"s1", "s2"})
    r1 = rd.table(r.get("s1", {}), "rbf.s1", {"centres", "width"})
    r2 = rd.table(r.get("s2", {}), "rbf.s2", {"centres", "widths"})
    rbf1 = Rbf1(
        centres=rd.vector(r1, "rbf.s1", "centres", None), width=rd.number(r1, "rbf.s1", "width")
    )
    for path, table in (("rbf.s1", r1), ("rbf.s2", r2)):
        nodes = table.get("centres")
        if isinstance(nodes, list) and len(nodes) > MAX_NODES:
            rd.errors.append(
                f"{path}.centres: {len(nodes)} nodes; at most {MAX_NODES} per network (the"
                " kernel's size and generation time grow with each)"
            )
            return None
    raw_c2 = r2.get("centres")
    if (
        not isinstance(raw_c2, list)
        or not raw_c2
        or any(not isinstance(e, list) or len(e) != 2 for e in raw_c2)
    ):
        rd.errors.append(
            f"rbf.s2.centres = {shown(raw_c2)}: must be a non-empty list of [x2, x3] pairs"
        )
        centres2: tuple[tuple[float, float], ...] = ((0.0, 0.0),)
    else:
        centres2 = tuple(
            rd.vector({"c": e}, f"rbf.s2.centres[{j}]", "c", 2) for j, e in enumerate(raw_c2)
        )
    rbf2 = Rbf2(centres=centres2, widths=rd.vector(r2, "rbf.s2", "widths", 2))

    ref = rd.table(top.get("reference", {}), "reference", {"terms"})
    reference = reference_terms(ref, rd)

    ini = rd.table(top.get("initial", {}), "initial", {"x", "W1", "W2"})
    initial = Initial(
        x=rd.vector(ini, "initial", "x", 3),
        W1=rd.vector(ini, "initial", "W1", len(rbf1.centres)),
        W2=rd.vector(ini, "initial", "W2", len(rbf2.centres)),
    )
    s = rd.table(top.get("simulation", {}), "simulation", {"duration", "substeps"})
    simulation = Simulation(
        duration=rd.number(s, "simulation", "duration"),
        substeps=rd.integer(s, "simulation", "substeps"),
    )
    im = rd.table(
        top.get("implementation", {}),
        "implementation",
        {"delay", "encoder_counts", "noise_std", "seed"},
    )
    implementation = Implementation(
        delay=rd.number(im, "implementation", "delay"),
        encoder_counts=rd.integer(im, "implementation", "encoder_counts"),
        noise_std=rd.vector(im, "implementation", "noise_std", 3),
        seed=rd.integer(im, "implementation", "seed"),
    )
    return Config(
        name, plant, controller, kc, rbf1, rbf2, reference, initial, simulation, implementation
    )


def reference_terms(ref: dict, rd: _Reader) -> Reference:
    """The [[reference.terms]] of a [reference] table (every config has them)."""
    terms = []
    raw_terms = ref.get("terms")
    if not isinstance(raw_terms, list) or not raw_terms:
        rd.errors.append(
            f"reference.terms = {shown(raw_terms)}: must be a non-empty array of tables"
        )
    else:
        for j, t in enumerate(raw_terms):
            path = f"reference.terms[{j}]"
            t = rd.table(t, path, {"amplitude", "omega", "phase"})
            terms.append(
                ReferenceTerm(**{f.name: rd.number(t, path, f.name) for f in fields(ReferenceTerm)})
            )
    return Reference(terms=tuple(terms))


# ---------------------------------------------------------------------------------------------
# Rules that need the whole configuration.


def _check(cfg: Config, errors: list[str]) -> None:
    def positive(path: str, v: float) -> None:
        if not v > 0:
            errors.append(f"{path} = {v!r}: must be > 0")

    def non_negative(path: str, v: float) -> None:
        if not v >= 0:
            errors.append(f"{path} = {v!r}: must be >= 0")

    pl = cfg.plant
    for k in ("J", "Dm", "Ct", "kt", "B", "beta_e", "Vt", "Ps"):
        positive(f"plant.{k}", getattr(pl, k))
    for f in fields(Friction):
        (positive if f.name.endswith("velocity") else non_negative)(
            f"plant.friction.{f.name}", getattr(pl.friction, f.name)
        )
    non_negative("plant.leakage.quadratic", pl.leakage.quadratic)
    for f in fields(Disturbance):
        non_negative(f"plant.disturbance.{f.name}", getattr(pl.disturbance, f.name))

    ct = cfg.controller
    for i, v in enumerate(ct.c):
        positive(f"controller.c[{i}]", v)
    for i, v in enumerate(ct.tau):
        positive(f"controller.tau[{i}]", v)
    for i, v in enumerate(ct.kb):
        positive(f"controller.kb[{i}]", v)
    positive("controller.Ts", ct.Ts)
    non_negative("controller.u_max", ct.u_max)
    im = cfg.implementation
    if not 0 <= im.delay <= 1:
        errors.append(
            f"implementation.delay = {im.delay!r}: must lie in [0, 1] (a fraction of Ts; a"
            " controller whose output arrives later than the next sample is not modelled)"
        )
    if im.encoder_counts < 0:
        errors.append(f"implementation.encoder_counts = {im.encoder_counts!r}: must be >= 0")
    for i, v in enumerate(im.noise_std):
        non_negative(f"implementation.noise_std[{i}]", v)
    if im.seed < 0:
        errors.append(f"implementation.seed = {im.seed!r}: must be >= 0")
    for i, v in enumerate(cfg.kc):
        positive(f"constraints.kc[{i}]", v)
    # width^2 and 1/width^2 enter the kernel and must fit the float build.
    widths = [("rbf.s1.width", cfg.rbf1.width)]
    widths += [(f"rbf.s2.widths[{i}]", v) for i, v in enumerate(cfg.rbf2.widths)]
    for path, w in widths:
        if not 1e-18 <= w <= 1e18:
            errors.append(
                f"{path} = {w!r}: must lie in [1e-18, 1e18] (width^2 and 1/width^2 must fit"
                " a float)"
            )
    for j, t in enumerate(cfg.reference.terms):
        if not 0 <= t.omega <= 1e6:
            errors.append(
                f"reference.terms[{j}].omega = {t.omega!r}: must lie in [0, 1e6] rad/s"
                " (y_d''' grows as omega^3)"
            )
    positive("simulation.duration", cfg.simulation.duration)
    if cfg.simulation.substeps < 1:
        errors.append(f"simulation.substeps = {cfg.simulation.substeps}: must be >= 1")

    # Assumption 1: |y_d| <= A0 < kc1. A0 is the sup-bound sum|a_k|.
    a0 = sum(abs(t.amplitude) for t in cfg.reference.terms)
    if not a0 < cfg.kc[0]:
        errors.append(
            f"constraints.kc[0] = {cfg.kc[0]!r}: Assumption 1 needs A0 = max|y_d| = {a0!r} < kc1"
        )
    # Theorem 1's proof sets kc1 = kb1 + A0: a wider kb1 lets x1 leave its bound.
    if cfg.controller.barrier == "log" and not ct.kb[0] + a0 <= cfg.kc[0] * (1 + 1e-12):
        errors.append(
            f"controller.kb[0] = {ct.kb[0]!r}: kb1 + A0 = {ct.kb[0] + a0!r}"
            f" must be <= kc1 = {cfg.kc[0]!r}"
            " (the proof of Theorem 1 takes kc1 = kb1 + A0)"
        )
    # The barrier set must lie inside the state bounds; the C init refuses it otherwise.
    for i in (1, 2):
        if not ct.kb[i] <= cfg.kc[i]:
            errors.append(
                f"controller.kb[{i}] = {ct.kb[i]!r}: must be <= kc{i + 1} = constraints.kc[{i}]"
                f" = {cfg.kc[i]!r} (a barrier wider than the state bound it protects)"
            )
    # Each network must respond over the whole box it is meant to learn: the intervals
    # [o_j - width, o_j + width] (where s_j > exp(-1)) of its nodes cover [-kc_i, kc_i].
    covered = [
        ("rbf.s1", "x2", [o for o in cfg.rbf1.centres], cfg.rbf1.width, cfg.kc[1]),
        ("rbf.s2", "x2", [o for o, _ in cfg.rbf2.centres], cfg.rbf2.widths[0], cfg.kc[1]),
        ("rbf.s2", "x3", [q for _, q in cfg.rbf2.centres], cfg.rbf2.widths[1], cfg.kc[2]),
    ]
    for path, state, centres, w, kc in covered:
        if not 1e-18 <= w <= 1e18:
            continue  # the width's own rule says it; coverage computed with it would mislead
        gaps = uncovered(sorted(centres), w, kc)
        if gaps:
            errors.append(
                f"{path}.centres: nodes o +- width (width = {w!r}) leave {state} in"
                f" {gaps_text(gaps)} uncovered, inside its bound +-{kc:.6g}: the network barely"
                " responds there"
            )
    x0 = cfg.initial.x
    for i in range(3):
        if not abs(x0[i]) < cfg.kc[i]:
            errors.append(
                f"initial.x[{i}] = {x0[i]!r}:"
                f" must satisfy |x{i + 1}(0)| < kc{i + 1} = {cfg.kc[i]!r}"
            )
    if not all(getattr(pl, k) > 0 for k in ("J", "Dm", "kt", "beta_e", "Vt", "Ps")):
        return  # the rules below divide by the plant's values; their own errors are listed
    # (9): g(x3,u) needs Ps - sign(u)*J*x3/Dm > 0 for both signs, i.e. |x3| < Dm*Ps/J.
    x3s = pl.x3_of_supply
    if not cfg.kc[2] < x3s:
        errors.append(
            f"constraints.kc[2] = {cfg.kc[2]!r}: the load pressure J*kc3/Dm = "
            f"{pl.J * cfg.kc[2] / pl.Dm:.6g} Pa must stay below the supply Ps = {pl.Ps:.6g} Pa "
            f"(kc3 < Dm*Ps/J = {x3s:.6g}), else g(x3,u) in (9) is undefined"
        )
    if not abs(x0[2]) < x3s:
        errors.append(
            f"initial.x[2] = {x0[2]!r}: load pressure J*x3/Dm = {pl.J * x0[2] / pl.Dm:.6g} Pa"
            f" is not inside the supply Ps = {pl.Ps:.6g} Pa"
        )


def uncovered(centres: list[float], w: float, kc: float) -> list[tuple[float, float]]:
    """Every stretch of [-kc, kc] outside each [o - w, o + w] (sorted centres)."""
    gaps, reach = [], -kc
    for o in centres:
        if o - w > reach and reach < kc:
            gaps.append((reach, min(o - w, kc)))
        reach = max(reach, o + w)
    if reach < kc:
        gaps.append((reach, kc))
    return gaps


def gaps_text(gaps: list[tuple[float, float]], most: int = 5) -> str:
    text = ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in gaps[:most])
    return text + (f" and {len(gaps) - most} more" if len(gaps) > most else "")


# A rule beyond this module's: takes a parsed Config, returns the problems it finds. The
# design's rules that need the derivation (codegen.scenario) come in this way, so that this
# module imports nothing of codegen.
Rule = Callable[["Config"], list[str]]


def read(path: str | Path) -> dict:
    """The TOML document at ``path``; ConfigError if it cannot be read or parsed."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE:
            raise ConfigError(str(path), [f"{size} bytes: a config is at most {MAX_FILE} bytes"])
        data = path.read_bytes()
    except OSError as e:
        raise ConfigError(str(path), [f"cannot read file: {e.strerror}"]) from e
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(
            str(path), [f"not UTF-8 text (byte {data[e.start]:#04x} at offset {e.start})"]
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(str(path), [f"malformed TOML: {shown(str(e), 200)}"]) from None
    except RecursionError:
        raise ConfigError(
            str(path), ["malformed TOML: arrays or inline tables nested too deeply"]
        ) from None
    except ValueError as e:  # e.g. an integer of more than 4300 digits
        raise ConfigError(str(path), [f"malformed TOML: {shown(str(e), 120)}"]) from None


def load(path: str | Path, rules: Sequence[Rule] = ()) -> Config:
    """Read and validate a scenario file; ``rules`` are run too, even when others failed.

    Raises
    ------
    ConfigError
        Listing every broken rule (a subclass of ``ValueError``); also for unreadable or
        malformed TOML.
    """
    return from_dict(read(path), name=Path(path).stem, source=str(path), rules=rules)


def name_errors(name: str) -> list[str]:
    """The config's name (its file name) is printed into every generated file's banner."""
    if _SAFE_NAME.match(name):
        return []
    return [
        f"name = {shown(name)} (the config's file name): letters, digits, '_', '-', '.', '+'"
        " only, starting with a letter or digit (it is printed into the generated C)"
    ]


# The config's name (its file name) is printed into every generated file's banner comment.
_SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*\Z")


def from_dict(
    raw: dict, name: str = "config", source: str = "<dict>", rules: Sequence[Rule] = ()
) -> Config:
    """Validate an already-parsed TOML document (see :func:`load`)."""
    rd = _Reader()
    rd.errors.extend(name_errors(name))
    cfg = _parse(raw, rd, name)
    if not rd.errors:
        try:
            _check(cfg, rd.errors)
        except ArithmeticError as e:  # a value so extreme that checking it overflowed
            rd.errors.append(f"a value is out of any usable range (checking it raised {e!r})")
        for rule in rules:  # each rule checks its own premises, so a rejected scenario
            rd.errors.extend(rule(cfg))  # lists every reason at once
    if rd.errors:
        raise ConfigError(source, rd.errors)
    return cfg
