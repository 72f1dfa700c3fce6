"""Fault handling of the generated C runtime: every status of init / step, case by case.

The contract (the header of each build of generated/manifest.json): a negative status is an
error, out->u is then the safe value 0 and the weights are untouched; SATURATED is a warning (u
clipped, weights advanced); out->u and out->z are always finite. Each case runs on the double
and the float build; the quadratic build (no barrier) only where it must behave differently.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pytest

from codegen import scenario
from codegen.manifest import BuildEntry
from conftest import MANIFEST, REPO
from verify.reference import controller, reference_signal
from verify.simulate import fill_params

NAN, INF = math.nan, math.inf
STATUS_NAMES = (
    "OK",
    "SATURATED",
    "ERR_PARAM",
    "ERR_NONFINITE",
    "ERR_BARRIER",
    "ERR_PRESSURE",
    "ERR_NUMERIC",
    "ERR_STATE",
)
INPUT_FIELDS = [("x", 0), ("x", 1), ("x", 2), ("yd", 0), ("yd", 1), ("yd", 2), ("yd", 3)]
POSITIVE_PARAMS = [
    ("c", 0),
    ("c", 1),
    ("c", 2),
    ("kb", 0),
    ("kb", 1),
    ("kb", 2),
    ("kc", 0),
    ("kc", 1),
    ("kc", 2),
    ("sigma", 0),
    ("sigma", 1),
    ("tau", 0),
    ("tau", 1),
    ("Ts", None),
    ("J", None),
    ("Dm", None),
    ("beta_e", None),
    ("Vt", None),
    ("kt", None),
    ("Ps", None),
]


def field_id(field) -> str:
    name, index = field
    return name if index is None else f"{name}[{index}]"


@dataclass(frozen=True)
class Build:
    """One compiled controller: its C names and the numbers that suit its precision."""

    name: str  # its role in the manifest
    prefix: str  # of the C functions and types
    enum: str  # of the status constants
    real: type  # numpy type of <prefix>real
    huge: float  # a large finite input
    tiny: float  # a subnormal input
    at: float  # relative step past kb that survives the x = alpha + z round trip


# real type -> (numpy type, huge, tiny, at) as in Build
PRECISION = {
    "double": (np.float64, 1e300, 5e-324, 1e-12),
    "float": (np.float32, 3e38, 1e-45, 1e-5),
}


def build_of(entry: BuildEntry) -> Build:
    """The Build of a manifest entry (of generated/ or of any other generated folder)."""
    return Build(entry.role, entry.prefix, entry.macro, *PRECISION[entry.real])


# The builds that enforce the state bounds and barriers (the log BLF, double and float), and
# the comparison build without them.
CONSTRAINED = [build_of(b) for b in MANIFEST.builds if b.constrained]
DOUBLE = build_of(MANIFEST.build("log"))
QUAD = build_of(MANIFEST.build("quadratic"))


@dataclass(frozen=True)
class Result:
    status: int
    u: float
    z: list[float]


class Api:
    """Thin, build-independent access to one controller build through cffi."""

    def __init__(self, ffi, lib, build: Build):
        self.ffi, self.lib, self.build = ffi, lib, build
        pre = build.prefix
        self._init = getattr(lib, pre + "init")
        self._step = getattr(lib, pre + "step")
        self.reset = getattr(lib, pre + "reset")
        self.params_default = getattr(lib, pre + "params_default")

    def code(self, name: str) -> int:
        return getattr(self.lib, self.build.enum + name)

    def codes(self) -> set[int]:
        return {self.code(n) for n in STATUS_NAMES}

    def params(self, cfg):
        return fill_params(self.ffi, self.build.prefix, cfg)

    def instance(self):
        return self.ffi.new(f"{self.build.prefix}t *")

    def init(self, c, p) -> int:
        return self._init(c, p)

    def new(self, cfg, p=None):
        """An initialised instance (from the config unless ``p`` is given)."""
        c = self.instance()
        assert self.init(c, self.params(cfg) if p is None else p) == self.code("OK")
        return c

    def new_input(self, x, yd):
        inp = self.ffi.new(f"{self.build.prefix}input_t *")
        inp.x, inp.yd = [float(v) for v in x], [float(v) for v in yd]
        return inp

    def new_output(self):
        """An output pre-filled with NaN, so a field the runtime does not write shows up."""
        out = self.ffi.new(f"{self.build.prefix}output_t *")
        out.u, out.z = NAN, [NAN] * 3
        return out

    def step(self, c, x, yd) -> Result:
        out = self.new_output()
        status = self._step(c, self.new_input(x, yd), out)
        return Result(status, out.u, list(out.z))

    def raw_step(self, c, inp, out) -> int:
        return self._step(c, inp, out)


def weights(c) -> tuple[str, ...]:
    """Current W1 and W2, bit for bit (float.hex is exact for double and float)."""
    return tuple(float(v).hex() for v in (*c.W1, *c.W2))


def nominal(cfg, t: float = 0.0) -> tuple[list[float], list[float]]:
    """An input inside every barrier and the pressure limit: the initial state at time t."""
    return list(cfg.initial.x), list(reference_signal(cfg, t))


def warmed(api: Api, cfg, steps: int = 3, p=None):
    """An instance (of ``p``, default the config's) after a few OK steps, so its weights
    differ from W1_0, W2_0."""
    c = api.new(cfg, p)
    for k in range(steps):
        assert api.step(c, *nominal(cfg, k * cfg.controller.Ts)).status == api.code("OK")
    assert weights(c) != weights_of(cfg)
    return c


def weights_of(cfg) -> tuple[str, ...]:
    return tuple(float(v).hex() for v in (*cfg.initial.W1, *cfg.initial.W2))


def assert_error(api: Api, r: Result, name: str) -> None:
    """The documented error code, the safe u = 0 and a finite z."""
    assert r.status == api.code(name), f"status {r.status}, expected {name}"
    assert r.u == 0.0
    assert all(math.isfinite(v) for v in r.z), r.z


@pytest.fixture(scope="module")
def shipped_cfg():
    return scenario.load(REPO / "configs" / "paper.toml")


@pytest.fixture(scope="module")
def cfg(shipped_cfg):
    """The shipped config without its valve limit, so each status is the fault's own (tests of
    saturation set u_max themselves)."""
    return dataclasses.replace(
        shipped_cfg, controller=dataclasses.replace(shipped_cfg.controller, u_max=0.0)
    )


@pytest.fixture(params=CONSTRAINED, ids=lambda b: b.name)
def api(request, clib) -> Api:
    ffi, lib = clib
    return Api(ffi, lib, request.param)


@pytest.fixture
def quad(clib) -> Api:
    ffi, lib = clib
    return Api(ffi, lib, QUAD)


# ---------------------------------------------------------------------------------------------
# Inputs: non-finite, huge and subnormal values in every field.


def with_value(cfg, field, value) -> tuple[list[float], list[float]]:
    x, yd = nominal(cfg)
    name, index = field
    (x if name == "x" else yd)[index] = value
    return x, yd


def test_nominal_input_is_ok(api, cfg):
    c = api.new(cfg)
    r = api.step(c, *nominal(cfg))
    assert r.status == api.code("OK")
    assert math.isfinite(r.u) and r.u != 0.0
    assert weights(c) != weights_of(cfg)


@pytest.mark.parametrize("value", [NAN, INF, -INF], ids=["nan", "+inf", "-inf"])
@pytest.mark.parametrize("field", INPUT_FIELDS, ids=field_id)
def test_nonfinite_input(api, cfg, field, value):
    c = warmed(api, cfg)
    before = weights(c)
    assert_error(api, api.step(c, *with_value(cfg, field, value)), "ERR_NONFINITE")
    assert weights(c) == before


@pytest.mark.parametrize("kind", ["+huge", "-huge", "+subnormal", "-subnormal"])
@pytest.mark.parametrize("field", INPUT_FIELDS, ids=field_id)
def test_extreme_finite_input(api, cfg, field, kind):
    magnitude = api.build.huge if kind.endswith("huge") else api.build.tiny
    value = -magnitude if kind.startswith("-") else magnitude
    c = warmed(api, cfg)
    before = weights(c)
    r = api.step(c, *with_value(cfg, field, value))
    assert r.status in api.codes()
    assert math.isfinite(r.u)
    assert all(math.isfinite(v) for v in r.z)
    if r.status < 0:
        assert r.u == 0.0
        assert weights(c) == before
    else:
        assert all(math.isfinite(float.fromhex(w)) for w in weights(c))


# ---------------------------------------------------------------------------------------------
# The barrier |z_i| < kb_i. Only z_i is placed near its barrier; the others are kept inside: z1
# and z2 exactly (x1 = yd, x2 = alpha1), z3 = -alpha2 by a widened kb3 when z3 is not the one
# tested. Ps is raised so that no state here trips the pressure check first.

WIDE_KB3 = 1e15  # kb3^2 = 1e30 is finite in float
WIDE_PS = 1e9  # x3 up to 29000 rad/s^2
PLACES = {"inside": lambda b: 0.999, "at": lambda b: 1.0 + b.at, "past": lambda b: 1.5}


def unbounded(p, api: Api):
    """Params with the state bounds kc out of reach, for tests of the checks behind them."""
    p.kc = [float(np.finfo(api.build.real).max)] * 3
    return p


def barrier_params(api: Api, cfg, index: int):
    p = api.params(cfg)
    p.Ps = WIDE_PS
    unbounded(p, api)  # the state bounds are tested on their own below
    if index != 2:
        p.kb[2] = WIDE_KB3
    return p


def barrier_state(cfg, index: int, z: float) -> tuple[list[float], list[float]]:
    """x with z_index = z and the earlier errors zero, from the reference alpha1, alpha2."""
    yd = reference_signal(cfg, 0.0)
    W1, W2 = cfg.initial.W1, cfg.initial.W2
    x1 = yd[0] + (z if index == 0 else 0.0)
    x2 = controller(cfg, [x1, 0.0, 0.0], yd, W1, W2)["alpha1"] + (z if index == 1 else 0.0)
    x3 = 0.0
    if index == 2:
        x3 = controller(cfg, [x1, x2, 0.0], yd, W1, W2)["alpha2"] + z
    return [float(x1), float(x2), float(x3)], list(yd)


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["+", "-"])
@pytest.mark.parametrize("place", list(PLACES))
@pytest.mark.parametrize("index", [0, 1, 2], ids=["z1", "z2", "z3"])
def test_barrier(api, cfg, index, place, sign):
    p = barrier_params(api, cfg, index)
    kb = p.kb[index]
    c = api.new(cfg, p)
    before = weights(c)
    r = api.step(c, *barrier_state(cfg, index, sign * PLACES[place](api.build) * kb))
    if place == "inside":
        assert r.status == api.code("OK")
        assert abs(r.z[index]) < kb
    else:
        assert_error(api, r, "ERR_BARRIER")
        assert abs(r.z[index]) >= kb  # the runtime reports the z that broke the barrier
        assert weights(c) == before
    assert math.copysign(1.0, r.z[index]) == sign


def exactly_at_kb(api: Api, cfg, p, index: int) -> tuple[list[float], list[float]]:
    """An input whose z_index, as the runtime computes it, is exactly kb_index.

    z1 and z2 are exact by construction (yd = 0 where it enters, so z = x - 0); z3 = x3 - alpha2
    is found by walking x3 ulp by ulp and reading back the z3 the runtime reports.
    """
    kb = p.kb[index]
    x, yd = barrier_state(cfg, index, 0.0)
    if index == 0:
        yd[0], x[0] = 0.0, kb
        x[1] = yd[1] - cfg.controller.c[0] * kb  # alpha1, so z2 = 0
        return x, yd
    if index == 1:
        yd[1], x[1] = 0.0, kb  # z1 = 0, so alpha1 = yd' = 0
        return x, yd
    real = api.build.real
    x3 = real(barrier_state(cfg, 2, kb)[0][2])
    for _ in range(64):
        x3 = np.nextafter(x3, real(-INF))  # start below: z3 < kb
    for _ in range(128):
        x[2] = float(x3)
        if api.step(api.new(cfg, p), x, yd).z[2] == kb:
            return x, yd
        x3 = np.nextafter(x3, real(INF))
    raise AssertionError("no x3 within 64 ulps gives z3 == kb3 exactly")


@pytest.mark.parametrize("index", [0, 1, 2], ids=["z1", "z2", "z3"])
def test_exactly_at_barrier_is_barrier(api, cfg, index):
    """|z_i| >= kb_i is ERR_BARRIER, equality included (at |z1| = kb1 the next z is 1/0: the
    barrier check must come before the finiteness check)."""
    p = barrier_params(api, cfg, index)
    x, yd = exactly_at_kb(api, cfg, p, index)
    c = api.new(cfg, p)
    r = api.step(c, x, yd)
    assert_error(api, r, "ERR_BARRIER")
    assert r.z[index] == p.kb[index]
    assert weights(c) == weights_of(cfg)


def barrier_margins(api: Api) -> tuple[float, ...]:
    """m_i of the build's conservative barrier check (its manifest entry)."""
    return MANIFEST.build(api.build.name).barrier_margin


def walk_down_until_ok(api, cfg, p, x, yd, ulps: int):
    """Step x3 down one ulp at a time until the build says OK: the OK result, and the z3 of
    every step before it (each must be ERR_BARRIER)."""
    real = api.build.real
    refused = []
    for _ in range(ulps):
        x[2] = float(np.nextafter(real(x[2]), real(-INF)))
        r = api.step(api.new(cfg, p), x, yd)
        if r.status == api.code("OK"):
            return r, refused
        assert_error(api, r, "ERR_BARRIER")
        refused.append(r.z[2])
    raise AssertionError(f"no OK within {ulps} ulps below kb3")


def test_the_barrier_check_keeps_the_rounding_margin(api, cfg):
    """Below kb3, by less than the margin m3 (z1 = z2 = 0 here, so G3 = 1), is ERR_BARRIER;
    the first z3 below kb3 - m3 is OK. The margin is a few ulps in double and
    about a dozen in float: walked ulp by ulp from z3 = kb3."""
    p = barrier_params(api, cfg, 2)
    x, yd = exactly_at_kb(api, cfg, p, 2)
    real = api.build.real
    kb, m = p.kb[2], barrier_margins(api)[2]
    limit = float(real(kb) - real(m))  # as the build computes it (G3 = 1)
    r, refused = walk_down_until_ok(api, cfg, p, x, yd, 1000)
    assert all(limit <= z < kb for z in refused)  # inside kb, but within the margin
    assert refused, "one ulp below kb3 was OK: the check keeps no margin"
    assert r.z[2] < limit
    assert kb - r.z[2] <= 2 * m  # and the margin is no wider than m3 (plus an ulp)


def test_the_margin_grows_with_the_square_of_the_earlier_gains(api, cfg):
    """With z2 at 0.9 kb2 the rounding of z3 is amplified by G3 = (1 - z2^2/kb2^2)^-2, about
    28: walked down ulp by ulp from z3 just above kb3, the first OK z3 lies below kb3 - m3 G3,
    and not much further (a margin growing with G3 rather than its square would say OK
    five times closer to kb3)."""
    p = barrier_params(api, cfg, 2)
    real = api.build.real
    kb, m = p.kb[2], barrier_margins(api)[2]
    x, yd = barrier_state(cfg, 2, kb)
    x[1] += 0.9 * p.kb[1]  # z2 = 0.9 kb2 (z1 = 0; alpha1 does not depend on x2)
    x[2] = float(controller(cfg, x, yd, cfg.initial.W1, cfg.initial.W2)["alpha2"]) + kb
    for _ in range(3):  # z3 = x3 - alpha2 has slope 1 in x3: put the runtime's z3 on kb3
        x[2] = float(real(x[2]) + (real(kb) - real(api.step(api.new(cfg, p), x, yd).z[2])))
    for _ in range(8):
        x[2] = float(np.nextafter(real(x[2]), real(INF)))
    r = api.step(api.new(cfg, p), x, yd)
    assert_error(api, r, "ERR_BARRIER")
    assert r.z[2] >= kb
    ratio = real(r.z[1]) / real(p.kb[1])
    growth = (real(1) / (real(1) - ratio * ratio)) ** 2  # G3, as the build computes it
    assert 25 < growth < 30
    limit = float(real(kb) - real(m) * growth)
    r, refused = walk_down_until_ok(api, cfg, p, x, yd, 5000)
    assert sum(z < kb for z in refused) > 0
    assert r.z[2] < limit
    assert kb - r.z[2] <= 2 * m * growth


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["+", "-"])
@pytest.mark.parametrize("index", [0, 1, 2], ids=["z1", "z2", "z3"])
def test_quadratic_has_no_barrier(quad, cfg, index, sign):
    p = barrier_params(quad, cfg, index)
    c = quad.new(cfg, p)
    r = quad.step(c, *barrier_state(cfg, index, sign * 1.5 * cfg.controller.kb[index]))
    assert r.status == quad.code("OK")
    assert math.isfinite(r.u) and r.u != 0.0
    assert weights(c) != weights_of(cfg)


# ---------------------------------------------------------------------------------------------
# The state bounds |x_i| < kc_i (log BLF builds): a state at or past its bound is refused before
# the kernel runs. Ps is raised so that x3 near kc3 is not a pressure fault instead.


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["+", "-"])
@pytest.mark.parametrize("place", ["at", "past"])
@pytest.mark.parametrize("index", [0, 1, 2])
def test_state_bound(api, cfg, index, place, sign):
    p = api.params(cfg)
    p.Ps = WIDE_PS
    c = warmed(api, cfg, p=p)
    before = weights(c)
    x, yd = nominal(cfg)
    kc = float(api.build.real(cfg.kc[index]))
    x[index] = sign * (kc if place == "at" else 1.5 * kc)
    assert_error(api, api.step(c, x, yd), "ERR_STATE")
    assert weights(c) == before


@pytest.mark.parametrize("index", [0, 1, 2])
def test_just_inside_the_state_bound_is_not_a_state_fault(api, cfg, index):
    p = api.params(cfg)
    p.Ps = WIDE_PS
    x, yd = nominal(cfg)
    real = api.build.real
    x[index] = float(np.nextafter(real(cfg.kc[index]), real(0)))
    r = api.step(api.new(cfg, p), x, yd)
    assert r.status in api.codes() - {api.code("ERR_STATE")}


def test_quadratic_has_no_state_bound(quad, cfg):
    x, yd = nominal(cfg)
    x[1] = 1.5 * cfg.kc[1]
    assert quad.step(quad.new(cfg), x, yd).status == quad.code("OK")


@pytest.mark.parametrize("index", [0, 1, 2])
def test_init_rejects_a_barrier_wider_than_its_state_bound(api, cfg, index):
    c = api.new(cfg)
    p = api.params(cfg)
    p.kb[index] = float(np.nextafter(api.build.real(p.kc[index]), api.build.real(INF)))
    assert api.init(c, p) == api.code("ERR_PARAM")
    assert_refused(api, c, cfg)
    p.kb[index] = p.kc[index]  # equal is allowed (configs/paper.toml has kb2 = kc2)
    assert api.init(c, p) == api.code("OK")


# ---------------------------------------------------------------------------------------------
# Load pressure |J x3 / Dm| < Ps, checked in the build's own arithmetic.


def pressure_edge(api: Api, p) -> float:
    """The smallest x3 > 0 with x3 * (J / Dm) >= Ps as the build computes it."""
    real = api.build.real
    k12, ps = real(p.J) / real(p.Dm), real(p.Ps)
    x3 = ps / k12
    while x3 * k12 < ps:
        x3 = np.nextafter(x3, real(INF))
    while np.nextafter(x3, real(0)) * k12 >= ps:
        x3 = np.nextafter(x3, real(0))
    return float(x3)


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["+", "-"])
@pytest.mark.parametrize("factor", [1.0, 1.5, 1e6], ids=["at", "past", "far"])
def test_pressure(api, cfg, factor, sign):
    p = api.params(cfg)
    c = warmed(api, cfg)
    before = weights(c)
    x, yd = nominal(cfg)
    x[2] = sign * factor * pressure_edge(api, p)
    assert_error(api, api.step(c, x, yd), "ERR_PRESSURE")
    assert weights(c) == before


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["+", "-"])
def test_pressure_just_inside_is_not_pressure(api, cfg, sign):
    p = api.params(cfg)
    real = api.build.real
    x, yd = nominal(cfg)
    x[2] = sign * float(np.nextafter(real(pressure_edge(api, p)), real(0)))
    r = api.step(api.new(cfg, unbounded(p, api)), x, yd)  # x3 here is past kc3
    assert r.status in api.codes() - {api.code("ERR_PRESSURE")}


def test_priority_nonfinite_pressure_barrier(api, cfg):
    """step checks the inputs, the pressure, the state bounds, then (after the kernel) the
    barriers."""
    p = api.params(cfg)
    c = api.new(cfg)
    x, yd = nominal(cfg)
    x[0] = yd[0] + 1.5 * cfg.controller.kb[0]  # outside barrier 1
    assert_error(api, api.step(c, x, yd), "ERR_BARRIER")
    x[1] = 1.5 * cfg.kc[1]  # and outside the speed bound
    assert_error(api, api.step(c, x, yd), "ERR_STATE")
    x[2] = 2.0 * pressure_edge(api, p)  # and outside the supply
    assert_error(api, api.step(c, x, yd), "ERR_PRESSURE")
    yd[3] = NAN  # and a NaN
    assert_error(api, api.step(c, x, yd), "ERR_NONFINITE")
    assert weights(c) == weights_of(cfg)


# ---------------------------------------------------------------------------------------------
# Saturation: a warning; u clipped to +-u_max, weights advance as without the limit.


def negative_u_state(cfg) -> tuple[list[float], list[float]]:
    yd = reference_signal(cfg, 0.0)
    x1 = yd[0] + 0.5 * cfg.controller.kb[0]
    alpha1 = controller(cfg, [x1, 0.0, 0.0], yd, cfg.initial.W1, cfg.initial.W2)["alpha1"]
    return [float(x1), float(alpha1) + 0.3, cfg.initial.x[2]], list(yd)


SATURATION_STATES = {"positive": lambda cfg: nominal(cfg), "negative": negative_u_state}


@pytest.mark.parametrize("state", list(SATURATION_STATES))
def test_saturated(api, cfg, state):
    x, yd = SATURATION_STATES[state](cfg)
    free = api.new(cfg, unbounded(api.params(cfg), api))  # the negative state is past kc2
    unlimited = api.step(free, x, yd)
    assert unlimited.status == api.code("OK")
    assert (unlimited.u > 0) == (state == "positive")

    p = unbounded(api.params(cfg), api)
    p.u_max = 0.01
    c = api.new(cfg, p)
    r = api.step(c, x, yd)
    assert r.status == api.code("SATURATED")
    assert abs(r.u) == p.u_max
    assert math.copysign(1.0, r.u) == math.copysign(1.0, unlimited.u)
    assert r.z == unlimited.z
    assert weights(c) == weights(free) != weights_of(cfg)


def test_u_max_equal_to_u_is_not_saturated(api, cfg):
    x, yd = nominal(cfg)
    u = api.step(api.new(cfg), x, yd).u
    p = api.params(cfg)
    p.u_max = abs(u)
    r = api.step(api.new(cfg, p), x, yd)
    assert r.status == api.code("OK")
    assert r.u == u


# ---------------------------------------------------------------------------------------------
# Numeric failure inside the kernel.


def huge_weights(api: Api, cfg):
    """W2 enters u and dW2 only (W1 would also push z3 past its barrier): dW2 overflows."""
    p = api.params(cfg)
    p.W2_0 = [float(np.finfo(api.build.real).max), *cfg.initial.W2[1:]]
    return p, nominal(cfg)


def overflowing_z(api: Api, cfg):
    x, yd = nominal(cfg)
    x[0], yd[0] = api.build.huge, -api.build.huge  # z1 = x1 - yd overflows to inf
    return unbounded(api.params(cfg), api), (x, yd)


def nan_z3(api: Api, cfg):
    """z1 = z2 = 0 with x2 = yd' so large that c1 x2 overflows: alpha2 = c1 yd' - c1 x2 + ...
    is inf - inf, so z3 is NaN. NaN is no distance: a numerical fault, not past a barrier."""
    x, yd = nominal(cfg)
    x[0] = yd[0]
    x[1] = yd[1] = float(np.finfo(api.build.real).max) / 100
    return unbounded(api.params(cfg), api), (x, yd)


@pytest.mark.parametrize(
    "case, expected",
    # an infinite z1 is past kb1, a NaN z3 is not
    [(huge_weights, "ERR_NUMERIC"), (overflowing_z, "ERR_BARRIER"), (nan_z3, "ERR_NUMERIC")],
    ids=["weights", "z", "nan-z3"],
)
def test_numeric(api, cfg, case, expected):
    p, (x, yd) = case(api, cfg)
    c = api.new(cfg, p)
    before = weights(c)
    assert_error(api, api.step(c, x, yd), expected)
    assert weights(c) == before


# ---------------------------------------------------------------------------------------------
# init: parameter validation, NULL pointers, uninitialised instances.


def set_param(p, field, value) -> None:
    name, index = field
    if index is None:
        setattr(p, name, value)
    else:
        getattr(p, name)[index] = value


def assert_refused(api: Api, c, cfg) -> None:
    """step on an instance that init did not accept: ERR_PARAM and u = 0."""
    assert_error(api, api.step(c, *nominal(cfg)), "ERR_PARAM")


@pytest.mark.parametrize("value", [0.0, -1.0, NAN, INF, -INF], ids=str)
@pytest.mark.parametrize("field", POSITIVE_PARAMS, ids=field_id)
def test_init_rejects_nonpositive(api, cfg, field, value):
    c = api.new(cfg)  # a working instance, which the failed init must disable
    assert api.step(c, *nominal(cfg)).status == api.code("OK")
    p = api.params(cfg)
    set_param(p, field, value)
    assert api.init(c, p) == api.code("ERR_PARAM")
    assert_refused(api, c, cfg)


@pytest.mark.parametrize("field", [("kb", 0), ("kb", 1), ("kb", 2)], ids=field_id)
def test_init_rejects_overflowing_derived_constant(api, cfg, field):
    p = api.params(cfg)
    set_param(p, field, float(np.finfo(api.build.real).max) / 2)  # finite, but kb^2 = inf
    c = api.instance()
    assert api.init(c, p) == api.code("ERR_PARAM")
    assert_refused(api, c, cfg)


@pytest.mark.parametrize("value", [-1.0, -1e-3, NAN, INF, -INF], ids=str)
def test_init_rejects_bad_u_max(api, cfg, value):
    p = api.params(cfg)
    p.u_max = value
    c = api.instance()
    assert api.init(c, p) == api.code("ERR_PARAM")
    assert_refused(api, c, cfg)


def test_init_accepts_u_max_zero_as_no_limit(api, cfg):
    p = api.params(cfg)
    p.u_max = 0.0
    c = api.instance()
    assert api.init(c, p) == api.code("OK")
    r = api.step(c, *nominal(cfg))
    assert r.status == api.code("OK") and r.u != 0.0


INITIAL_WEIGHTS = [
    (name, i)
    for name, size in (("W1_0", "N1"), ("W2_0", "N2"))
    for i in range(MANIFEST.sizes[size])
]


@pytest.mark.parametrize("value", [NAN, INF, -INF], ids=["nan", "+inf", "-inf"])
@pytest.mark.parametrize("name, index", INITIAL_WEIGHTS)
def test_init_rejects_nonfinite_initial_weight(api, cfg, name, index, value):
    p = api.params(cfg)
    getattr(p, name)[index] = value
    c = api.instance()
    assert api.init(c, p) == api.code("ERR_PARAM")
    assert_refused(api, c, cfg)


def test_init_null_pointers(api, cfg):
    assert api.init(api.ffi.NULL, api.params(cfg)) == api.code("ERR_PARAM")
    c = api.new(cfg)
    assert api.init(c, api.ffi.NULL) == api.code("ERR_PARAM")
    assert_refused(api, c, cfg)


def test_never_initialised_instance_is_refused(api, cfg):
    c = api.instance()  # ffi.new zeroes it
    assert_refused(api, c, cfg)
    api.reset(c)  # ignored: the weights stay as they are
    assert all(w == 0.0 for w in (*c.W1, *c.W2))


def test_step_null_pointers(api, cfg):
    ffi = api.ffi
    c = api.new(cfg)
    inp = api.new_input(*nominal(cfg))
    for instance, given in ((ffi.NULL, inp), (c, ffi.NULL)):
        out = api.new_output()
        assert api.raw_step(instance, given, out) == api.code("ERR_PARAM")
        assert out.u == 0.0 and all(math.isfinite(v) for v in out.z)
    assert api.raw_step(c, inp, ffi.NULL) == api.code("ERR_PARAM")  # must not crash
    assert weights(c) == weights_of(cfg)


# ---------------------------------------------------------------------------------------------
# Recovery and reset.


def nan_in_x(cfg, x, yd):
    x[1] = NAN


def inf_in_yd(cfg, x, yd):
    yd[3] = -INF


def past_pressure(cfg, x, yd):
    x[2] = 2.0 * cfg.plant.x3_of_supply


def past_barrier(cfg, x, yd):
    x[0] = yd[0] - 1.5 * cfg.controller.kb[0]


FAULTS = {
    "nan-x": (nan_in_x, "ERR_NONFINITE"),
    "inf-yd": (inf_in_yd, "ERR_NONFINITE"),
    "pressure": (past_pressure, "ERR_PRESSURE"),
    "barrier": (past_barrier, "ERR_BARRIER"),
}


@pytest.mark.parametrize("fault", list(FAULTS))
def test_recovery_after_fault(api, cfg, fault):
    """A faulty sample leaves no trace: later steps equal those of a controller never faulted."""
    inject, expected = FAULTS[fault]
    faulted, clean = api.new(cfg), api.new(cfg)
    ts = [k * cfg.controller.Ts for k in range(8)]
    for k, t in enumerate(ts):
        if k == 4:
            x, yd = nominal(cfg, t)
            inject(cfg, x, yd)
            before = weights(faulted)
            assert_error(api, api.step(faulted, x, yd), expected)
            assert weights(faulted) == before
        a, b = api.step(faulted, *nominal(cfg, t)), api.step(clean, *nominal(cfg, t))
        assert a.status == b.status == api.code("OK")
        assert (a.u, a.z) == (b.u, b.z)
        assert weights(faulted) == weights(clean)


def test_reset_restores_initial_weights(api, cfg):
    c = warmed(api, cfg, steps=5)
    fresh = api.new(cfg)
    expected = weights(fresh)
    api.reset(c)
    assert weights(c) == expected
    x, yd = nominal(cfg)
    a, b = api.step(c, x, yd), api.step(fresh, x, yd)
    assert (a.status, a.u, a.z) == (b.status, b.u, b.z)
    assert weights(c) == weights(fresh)


def test_reset_uses_params_given_to_init(api, cfg):
    p = api.params(cfg)
    given = [(-1.0) ** i * (i + 0.5) for i in range(len(p.W1_0))]
    p.W1_0 = given
    c = api.new(cfg, p)
    p.W1_0 = [9.0] * len(given)  # init copied the parameters: later edits must not leak in
    api.step(c, *nominal(cfg))
    api.reset(c)
    assert list(c.W1) == given


def test_reset_null_does_not_crash(api):
    api.reset(api.ffi.NULL)


# ---------------------------------------------------------------------------------------------
# params_default carries the config the code was generated from.


def param_fields(api: Api) -> list[str]:
    return [name for name, _ in api.ffi.typeof(f"{api.build.prefix}params_t").fields]


def as_list(value) -> list[float]:
    return [float(v) for v in value] if not isinstance(value, (int, float)) else [float(value)]


def test_params_default_equals_config(ctrl_build, clib, shipped_cfg):
    """Every build of the manifest, the comparison build too."""
    ffi, lib = clib
    api = Api(ffi, lib, build_of(ctrl_build))
    defaults = ffi.new(f"{api.build.prefix}params_t *")
    api.params_default(defaults)
    expected_params = fill_params(ffi, DOUBLE.prefix, shipped_cfg)  # as doubles
    real = api.build.real
    fields = param_fields(api)
    assert set(fields) == set(param_fields(Api(ffi, api.lib, DOUBLE)))
    for name in fields:
        expected = [float(real(v)) for v in as_list(getattr(expected_params, name))]
        if name in ("kb", "kc") and real is np.float32:  # checked bounds: toward zero in float
            values = as_list(getattr(expected_params, name))
            expected = [
                float(np.nextafter(real(v), real(0))) if e > v else e
                for v, e in zip(values, expected, strict=True)
            ]
        got = as_list(getattr(defaults, name))
        assert [v.hex() for v in got] == [v.hex() for v in expected], name


# ---------------------------------------------------------------------------------------------
# Near the supply pressure g(x3, u) -> 0 and u = v/g grows without bound: u_max must hold it.


def near_supply_state(cfg) -> tuple[list[float], list[float]]:
    """A state inside every barrier with the load pressure 1 ppm below the supply."""
    yd = reference_signal(cfg, 0.0)
    kb = np.asarray(cfg.controller.kb)
    z1, z2 = (
        g.ravel()
        for g in np.meshgrid(
            np.linspace(-0.95, 0.95, 39) * kb[0], np.linspace(-0.99, 0.99, 199) * kb[1]
        )
    )
    x = np.column_stack(
        [
            yd[0] + z1,
            yd[1] - cfg.controller.c[0] * z1 + z2,
            np.full_like(z1, cfg.plant.x3_of_supply * (1 - 1e-6)),
        ]
    )
    n = len(x)
    W1, W2 = np.tile(cfg.initial.W1, (n, 1)), np.tile(cfg.initial.W2, (n, 1))
    z = controller(cfg, x, np.tile(yd, (n, 1)), W1, W2)["z"]
    inside = np.nonzero(np.all(np.abs(z) < 0.99 * kb, axis=1))[0]
    assert len(inside), "no in-barrier state near the supply pressure"
    return [float(v) for v in x[inside[0]]], list(yd)


def test_u_stays_within_u_max_near_the_supply(api, cfg, shipped_cfg):
    x, yd = near_supply_state(cfg)  # x3 past kc3: the state bound would refuse it first
    unlimited = api.step(api.new(cfg, unbounded(api.params(cfg), api)), x, yd)
    assert unlimited.status == api.code("OK")
    assert abs(unlimited.u) > 1e3  # what the law asks for here, unlimited
    shipped = unbounded(api.params(shipped_cfg), api)
    r = api.step(api.new(shipped_cfg, shipped), x, yd)  # the shipped u_max
    assert r.status == api.code("SATURATED")
    assert abs(r.u) == shipped_cfg.controller.u_max > 0


# ---------------------------------------------------------------------------------------------
# law(): the same computation as step, nothing advanced.


def test_law_is_step_without_the_update(api, cfg):
    c = warmed(api, cfg)
    x, yd = nominal(cfg, 3 * cfg.controller.Ts)
    ffi = api.ffi
    real = f"{api.build.prefix}real[]"
    W1, W2 = ffi.new(real, list(c.W1)), ffi.new(real, list(c.W2))
    dW1, dW2 = ffi.new(real, len(W1)), ffi.new(real, len(W2))
    out = api.new_output()
    before = weights(c)
    status = getattr(api.lib, f"{api.build.prefix}law")(
        c, api.new_input(x, yd), W1, W2, out, dW1, dW2
    )
    assert weights(c) == before  # law advanced nothing
    r = api.step(c, x, yd)
    assert status == r.status == api.code("OK")
    assert out.u == r.u and list(out.z) == r.z
    real_t = api.build.real
    Ts = real_t(cfg.controller.Ts)
    expected = [float(real_t(w) + Ts * real_t(d)) for w, d in zip(W1, dW1, strict=True)]
    assert [float(v) for v in c.W1] == expected


def test_law_rejects_nonfinite_weights(api, cfg):
    c = api.new(cfg)
    x, yd = nominal(cfg)
    ffi = api.ffi
    real = f"{api.build.prefix}real[]"
    W1 = ffi.new(real, [NAN, *cfg.initial.W1[1:]])
    W2 = ffi.new(real, list(cfg.initial.W2))
    dW1, dW2 = ffi.new(real, len(W1)), ffi.new(real, len(W2))
    out = api.new_output()
    law = getattr(api.lib, f"{api.build.prefix}law")
    assert law(c, api.new_input(x, yd), W1, W2, out, dW1, dW2) == api.code("ERR_NONFINITE")
    assert out.u == 0.0 and list(dW1) == [0.0] * len(W1)


def test_law_zeroes_the_rates_on_every_error_even_err_param(api, cfg):
    """The header: dW1, dW2 are zero on any error, ERR_PARAM included (arrays filled with NaN
    first, so that an unwritten output shows)."""
    ffi, law = api.ffi, getattr(api.lib, f"{api.build.prefix}law")
    real = f"{api.build.prefix}real[]"
    x, yd = nominal(cfg)
    W1, W2 = ffi.new(real, list(cfg.initial.W1)), ffi.new(real, list(cfg.initial.W2))
    not_ready = ffi.new(f"{api.build.prefix}t *")  # zeroed: never initialised
    calls = {
        "instance not initialised": (not_ready, api.new_input(x, yd), api.new_output()),
        "input NULL": (api.new(cfg), ffi.NULL, api.new_output()),
        "output NULL": (api.new(cfg), api.new_input(x, yd), ffi.NULL),
    }
    for what, (c, inp, out) in calls.items():
        dW1, dW2 = ffi.new(real, [NAN] * len(W1)), ffi.new(real, [NAN] * len(W2))
        assert law(c, inp, W1, W2, out, dW1, dW2) == api.code("ERR_PARAM"), what
        assert list(dW1) == [0.0] * len(W1) and list(dW2) == [0.0] * len(W2), what


@pytest.mark.parametrize("fault", ["ERR_BARRIER", "ERR_NUMERIC"])
def test_law_zeroes_the_rates_on_a_fault_found_after_the_kernel(api, cfg, fault):
    """The kernel has written dW1, dW2 when z turns out past a barrier or a rate overflows:
    law still returns them zero (NaN-filled arrays first, so an unwritten output shows)."""
    ffi, law = api.ffi, getattr(api.lib, f"{api.build.prefix}law")
    real = f"{api.build.prefix}real[]"
    if fault == "ERR_BARRIER":
        p = barrier_params(api, cfg, 0)
        x, yd = barrier_state(cfg, 0, 1.5 * p.kb[0])
    else:
        p, (x, yd) = huge_weights(api, cfg)
    c = api.new(cfg, p)
    W1, W2 = ffi.new(real, list(c.W1)), ffi.new(real, list(c.W2))
    dW1, dW2 = ffi.new(real, [NAN] * len(W1)), ffi.new(real, [NAN] * len(W2))
    out = api.new_output()
    assert law(c, api.new_input(x, yd), W1, W2, out, dW1, dW2) == api.code(fault)
    assert out.u == 0.0
    assert list(dW1) == [0.0] * len(W1) and list(dW2) == [0.0] * len(W2)
