"""Dimensional analysis of the paper: every term of every equation against the units of its symbols.

The units are data (``verify/data/units.toml``): each symbol's unit as printed (Table 1, the
text, Section 4, the config), or, where the paper prints none, the one equation that implies it.
Every equation (the model (1)-(9), the printed (13)-(52), the derived laws, the claims, the
Assumptions, Section 4's data, the implementation's) is then checked term by term: each term of
a sum has the units of the left-hand side, both sides of a sum inside agree, every argument of
exp/log/sin/cos/tanh is a pure number.

Units are vectors of exponents over (kg, m, s, V, rad); ``sympy.physics.units`` turns the
printed units into them. An implied unit is solved for: each symbol without a printed unit has
unknown exponents, and the terms of its implying equation that hold it are equations for them,
eliminated one at a time (a term that would contradict what is already fixed is left to be
reported as a failure, not used). Two readings of the radian: SI's rad = 1 (the house rule) and
the radian kept as a base unit, which shows which per-radian labels of the paper rely on rad = 1.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import sympy as sp
from sympy.physics import units as U
from sympy.physics.units.systems.si import SI, dimsys_SI

DATA = Path(__file__).with_name("data") / "units.toml"

BASE = ("kg", "m", "s", "V", "rad")
Vec = tuple  # of len(BASE) exponents
ZERO: Vec = (sp.Integer(0),) * len(BASE)
TIME: Vec = (0, 0, 1, 0, 0)

D = sp.Function("D")  # d/dt
P = sp.Function("P")  # partial derivative P(a, b) = da/db
_UNARY_PURE = (sp.exp, sp.log, sp.sin, sp.cos, sp.tan, sp.tanh, sp.sinh, sp.cosh)
_RELATION = re.compile(r"\s(<=|>=|<|>|=)\s")

# Unit names allowed in the data, as sympy quantities; the angle is counted separately.
_UNITS = {
    "kg": U.kilogram,
    "m": U.meter,
    "s": U.second,
    "N": U.newton,
    "Pa": U.pascal,
    "V": U.volt,
    "A": U.ampere,
    "W": U.watt,
}
_ANGLES = {"rad": sp.Integer(1), "deg": sp.Integer(1)}  # exponent 1 of the angle per unit
_DIM_INDEX = {"mass": 0, "length": 1, "time": 2, "current": 3}


def _si_vector(q) -> Vec:
    """(kg, m, s, V, rad) exponents of a sympy unit quantity (no angle in it)."""
    deps = dimsys_SI.get_dimensional_dependencies(SI.get_dimensional_expr(q))
    e = [sp.Integer(0)] * 4
    for dim, p in deps.items():
        name = str(dim.name)
        if name not in _DIM_INDEX:
            raise ValueError(f"unit {q}: dimension {name} is not one of {', '.join(_DIM_INDEX)}")
        e[_DIM_INDEX[name]] += sp.nsimplify(p)
    mass, length, time, current = e  # current to volts: A = kg m^2 s^-3 V^-1
    return (mass + current, length + 2 * current, time - 3 * current, -current, sp.Integer(0))


def parse_unit(text: str) -> Vec:
    """A unit written over kg m s N Pa V A W rad deg (SymPy syntax; "1" for none), as a vector.

    Raises ValueError naming the text for an unknown name or a non-monomial unit.
    """
    names = {n: sp.Symbol(n) for n in (*_UNITS, *_ANGLES)}
    try:
        expr = sp.sympify(text, locals=names)
    except (sp.SympifyError, SyntaxError, TypeError) as exc:
        raise ValueError(f"unit {text!r}: not a unit expression ({exc})") from None
    unknown = {str(s) for s in expr.free_symbols} - set(names)
    if unknown:
        raise ValueError(f"unit {text!r}: unknown unit name(s) {', '.join(sorted(unknown))}")
    vec = list(ZERO)
    for base, power in sp.powsimp(expr).as_powers_dict().items():
        if base.is_number and power.is_number:
            continue  # a scale factor: units only
        if not (base.is_Symbol and power.is_Rational):
            raise ValueError(f"unit {text!r}: {base}**{power} is not a unit power")
        if str(base) in _ANGLES:
            vec[4] += power
        else:
            for i, p in enumerate(_si_vector(_UNITS[str(base)])):
                vec[i] += p * power
    return tuple(sp.nsimplify(v) for v in vec)


def fmt(vec: Vec, angle: bool = True) -> str:
    """'kg m^2 s^-2' style; '1' for a pure number. ``angle=False`` drops rad (rad = 1)."""
    parts = []
    for name, p in zip(BASE, vec, strict=True):
        if name == "rad" and not angle:
            continue
        p = Fraction(str(p)) if not isinstance(p, (int, Fraction)) else Fraction(p)
        if p == 0:
            continue
        parts.append(name if p == 1 else f"{name}^{p}")
    return " ".join(parts) or "1"


# ---------------------------------------------------------------------------------------------
# Data


@dataclass(frozen=True)
class Quantity:
    symbol: str
    source: str
    unit: str | None = None  # as printed (or given by the config)
    implied_by: str | None = None  # the equation id that fixes an unprinted unit
    read_as: str | None = None  # where the printed unit is a misprint: the reading used
    printed: str | None = None
    note: str = ""


@dataclass(frozen=True)
class Equation:
    id: str
    where: str
    text: str  # "lhs = rhs" (or <=, <, >=, >)
    origin: str = "model"  # model | printed | derived | claim | data | config
    note: str = ""


@dataclass(frozen=True)
class Table:
    quantities: tuple[Quantity, ...]
    equations: tuple[Equation, ...]
    vocabulary: dict[str, str] = field(default_factory=dict)


def load(path: Path = DATA) -> Table:
    """The unit table: quantities, the non-printed equations and the vocabulary."""
    raw = tomllib.loads(Path(path).read_text())
    return table_from_dict(raw)


def table_from_dict(raw: dict) -> Table:
    """A :class:`Table` from the parsed TOML (tests plant errors in a copy of it)."""
    qs = []
    for q in raw.get("quantity", []):
        unknown = set(q) - {f.name for f in Quantity.__dataclass_fields__.values()}
        if unknown:
            raise ValueError(f"quantity {q.get('symbol')!r}: unknown field(s) {sorted(unknown)}")
        if ("unit" in q) == ("implied_by" in q):
            raise ValueError(
                f"quantity {q.get('symbol')!r}: give exactly one of unit (printed) or implied_by"
            )
        qs.append(Quantity(**q))
    eqs = []
    for e in raw.get("equation", []):
        unknown = set(e) - {f.name for f in Equation.__dataclass_fields__.values()}
        if unknown or not {"id", "where", "text"} <= set(e):
            raise ValueError(
                f"equation {e.get('id')!r}: needs id, where, text; unknown field(s)"
                f" {sorted(unknown)}"
            )
        eqs.append(Equation(**e))
    symbols = [q.symbol for q in qs]
    dup = {s for s in symbols if symbols.count(s) > 1}
    if dup:
        raise ValueError(f"quantity symbol(s) given twice: {', '.join(sorted(dup))}")
    return Table(tuple(qs), tuple(eqs), dict(raw.get("vocabulary", {})))


# ---------------------------------------------------------------------------------------------
# Units as linear forms: a known exponent vector plus powers of the unknown units of implied
# symbols, [term] = const + sum_q p_q [q]; exact rational arithmetic.


@dataclass(frozen=True)
class Lin:
    const: tuple[Fraction, ...]
    powers: tuple[tuple[str, Fraction], ...] = ()

    @staticmethod
    def known(v) -> Lin:
        return Lin(tuple(Fraction(str(sp.nsimplify(x))) for x in v))

    @staticmethod
    def unknown(symbol: str) -> Lin:
        return Lin(_FZERO, ((symbol, Fraction(1)),))

    def __add__(self, o: Lin) -> Lin:
        p = dict(self.powers)
        for k, c in o.powers:
            p[k] = p.get(k, 0) + c
        return Lin(
            tuple(a + b for a, b in zip(self.const, o.const, strict=True)),
            tuple(sorted((k, c) for k, c in p.items() if c != 0)),
        )

    def __mul__(self, k) -> Lin:
        k = Fraction(k)
        return Lin(
            tuple(a * k for a in self.const),
            tuple((n, c * k) for n, c in self.powers if c * k != 0),
        )

    def __sub__(self, o: Lin) -> Lin:
        return self + o * -1

    def substitute(self, sol: dict[str, Lin]) -> Lin:
        out = Lin(self.const)
        for n, c in self.powers:
            out = out + (sol[n] * c if n in sol else Lin(_FZERO, ((n, c),)))
        return out


_FZERO = (Fraction(0),) * len(BASE)
LZERO = Lin(_FZERO)
LTIME = Lin.known(TIME)


@dataclass(frozen=True)
class Constraint:
    """One term of an equation that must have the units ``want``."""

    eq: str
    term: object  # the sympy term (printed only where it fails)
    got: Lin
    want: Lin


class _Walker:
    def __init__(self, units: dict[str, Lin], eq: str):
        self.units, self.eq = units, eq
        self.out: list[Constraint] = []

    def constrain(self, term, got: Lin, want: Lin) -> None:
        self.out.append(Constraint(self.eq, term, got, want))

    def unit(self, e) -> Lin:
        if e.is_number:
            return LZERO
        if e.is_Symbol:
            if e.name not in self.units:
                raise ValueError(f"{self.eq}: symbol {e} has no unit in the table")
            return self.units[e.name]
        if e.is_Add or isinstance(e, (sp.Min, sp.Max)):
            first = self.unit(e.args[0])
            for a in e.args[1:]:
                self.match(a, first)
            return first
        if e.is_Mul:
            out = LZERO
            for a in e.args:
                out = out + self.unit(a)
            return out
        if e.is_Pow:
            base, p = e.args
            if p.is_Rational:
                return self.unit(base) * Fraction(int(p.p), int(p.q))
            self.match(p, LZERO)
            self.match(base, LZERO)
            return LZERO
        if isinstance(e, _UNARY_PURE):
            self.match(e.args[0], LZERO)
            return LZERO
        if isinstance(e, sp.sign):
            self.unit(e.args[0])
            return LZERO
        if isinstance(e, sp.Abs):
            return self.unit(e.args[0])
        if e.func == D:
            return self.unit(e.args[0]) - LTIME
        if e.func == P:
            return self.unit(e.args[0]) - self.unit(e.args[1])
        raise ValueError(f"{self.eq}: cannot take the units of {e}")

    def match(self, e, want: Lin) -> None:
        """Constrain e (each term, if a sum) to the units ``want``."""
        if e.is_Add:
            for a in e.args:
                self.match(a, want)
            return
        if e.is_Mul:  # a monomial times one sum, as in (1/g)(...): each term of the sum
            sums = [a for a in e.args if a.is_Add]
            rest = sp.Mul(*(a for a in e.args if a not in sums))
            if len(sums) == 1 and not rest.has(sp.Add):
                self.match(sums[0], want - self.unit(rest))
                return
        self.constrain(e, self.unit(e), want)


class _Parsed:
    """The table's equations parsed once: (lhs, relation, rhs) by id."""

    def __init__(self, table: Table, eqs: Iterable[Equation]):
        names = _names(table)
        vocab = {}
        for k, v in table.vocabulary.items():  # a vocabulary entry may use earlier ones
            vocab[k] = sp.sympify(v, locals={**names, **vocab})
        self.local = {**vocab, **names}
        self.eqs = {e.id: e for e in eqs}
        self._done: dict[str, tuple] = {}

    def __call__(self, eq_id: str):
        if eq_id not in self._done:
            eq = self.eqs[eq_id]
            m = _RELATION.search(eq.text)
            if m is None:
                raise ValueError(f"{eq.id}: {eq.text!r} has no ' = ' or ' <= ' relation")
            sides = eq.text[: m.start()], eq.text[m.end() :]
            try:
                lhs, rhs = (sp.sympify(s, locals=self.local) for s in sides)
            except (sp.SympifyError, SyntaxError, TypeError) as exc:
                raise ValueError(f"{eq.id}: cannot parse {eq.text!r} ({exc})") from None
            self._done[eq_id] = (lhs, m.group(1), rhs)
        return self._done[eq_id]

    def constraints(self, eq_id: str, units: dict[str, Lin]) -> tuple[Lin, list[Constraint]]:
        lhs, _, rhs = self(eq_id)
        w = _Walker(units, eq_id)
        want = w.unit(lhs)
        w.match(rhs, want)
        return want, w.out


def _names(table: Table) -> dict[str, object]:
    names: dict[str, object] = {q.symbol: sp.Symbol(q.symbol) for q in table.quantities}
    names.update(D=D, P=P, Abs=sp.Abs, Min=sp.Min, Max=sp.Max, sign=sp.sign)
    return names


# ---------------------------------------------------------------------------------------------
# Solving for implied units and checking every term


@dataclass(frozen=True)
class Term:
    term: str
    got: str
    want: str


@dataclass(frozen=True)
class EquationCheck:
    id: str
    where: str
    origin: str
    unit: str  # of the left-hand side, rad = 1
    ok: bool  # every term, rad = 1 (SI)
    ok_angle: bool  # every term with the radian kept as a base unit
    failures: tuple[Term, ...]  # rad = 1
    n_terms: int
    failures_angle: tuple[Term, ...] = ()  # with the radian kept
    symbols: frozenset[str] = frozenset()
    note: str = ""


@dataclass(frozen=True)
class QuantityCheck:
    symbol: str
    source: str
    printed: str | None
    unit: str  # found, rad = 1
    unit_angle: str  # found, radian kept
    implied_by: str | None
    determined: bool
    note: str = ""


@dataclass(frozen=True)
class Misprint:
    """A printed unit that differs from its reading: the equations it breaks as printed."""

    symbol: str
    printed: str
    read_as: str
    breaks: tuple[str, ...]  # equations holding the symbol: pass as read, fail as printed
    downstream: tuple[str, ...]  # equations without it that fail through implied units


@dataclass(frozen=True)
class Result:
    quantities: tuple[QuantityCheck, ...]
    equations: tuple[EquationCheck, ...]
    misprints: tuple[Misprint, ...]

    @property
    def failed(self) -> list[EquationCheck]:
        return [e for e in self.equations if not e.ok]

    def equation(self, eq_id: str) -> EquationCheck:
        return next(e for e in self.equations if e.id == eq_id)


def _known_units(table: Table, angle: bool, use: dict[str, str] | None = None) -> dict[str, Lin]:
    units: dict[str, Lin] = {}
    for q in table.quantities:
        text = (use or {}).get(q.symbol) or q.read_as or q.unit
        if text is None:
            units[q.symbol] = Lin.unknown(q.symbol)
        else:
            v = parse_unit(text)
            units[q.symbol] = Lin.known(v if angle else (*v[:4], 0))
    return units


def _dims(angle: bool) -> range:
    return range(len(BASE)) if angle else range(4)


def _solve(table: Table, parsed: _Parsed, units: dict[str, Lin], angle: bool) -> dict[str, Lin]:
    """Fix each implied unit from its equation's terms that hold it, one term at a time.

    A term that would contradict what is already fixed is skipped (it is reported as a failure
    by the check). In the rad = 1 reading the angle exponent is 0 throughout.
    """
    sol: dict[str, Lin] = {}
    for q in table.quantities:
        if q.implied_by is None:
            continue
        if q.implied_by not in parsed.eqs:
            raise ValueError(f"quantity {q.symbol}: implied_by {q.implied_by!r} is no equation")
        for c in parsed.constraints(q.implied_by, units)[1]:
            if q.symbol not in {n for n, _ in (*c.got.powers, *c.want.powers)}:
                continue
            r = (c.got - c.want).substitute(sol)
            if not r.powers:
                continue  # consistent or contradicting: for the check to say
            free = sorted(r.powers, key=lambda nc: (nc[0] != q.symbol, nc[0]))
            name, coef = free[0]
            rest = Lin(r.const, tuple(nc for nc in r.powers if nc[0] != name))
            value = rest * (-1 / coef)
            if not angle:
                value = Lin((*value.const[:4], Fraction(0)), value.powers)
            sol = {k: v.substitute({name: value}) for k, v in sol.items()}
            sol[name] = value
    return sol


def _equal(a: Lin, b: Lin, dims: range) -> bool:
    d = a - b
    return not d.powers and all(d.const[i] == 0 for i in dims)


def _fmt(v: Lin, angle: bool) -> str:
    return fmt(v.const, angle) if not v.powers else "undetermined"


def _evaluate(parsed: _Parsed, ids: Iterable[str], units: dict[str, Lin], angle: bool):
    dims = _dims(angle)
    out = {}
    for i in ids:
        want, cs = parsed.constraints(i, units)
        fails = tuple(
            Term(sp.sstr(c.term), _fmt(c.got, angle), _fmt(c.want, angle))
            for c in cs
            if not _equal(c.got, c.want, dims)
        )
        out[i] = (_fmt(want, angle), fails, len(cs))
    return out


def check(table: Table, extra: Iterable[Equation] = ()) -> Result:
    """Solve the implied units and check every equation (the table's and ``extra``)."""
    all_eqs = [*table.equations, *extra]
    ids = [e.id for e in all_eqs]
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        raise ValueError(f"equation id(s) given twice: {', '.join(sorted(dup))}")
    parsed = _Parsed(table, all_eqs)

    def resolved(angle: bool, use=None) -> dict[str, Lin]:
        units = _known_units(table, angle, use)
        sol = _solve(table, parsed, units, angle)
        return {k: v.substitute(sol) for k, v in units.items()}

    res = {angle: resolved(angle) for angle in (False, True)}
    si = _evaluate(parsed, ids, res[False], angle=False)
    ang = _evaluate(parsed, ids, res[True], angle=True)

    def symbols(i: str) -> frozenset[str]:
        lhs, _, rhs = parsed(i)
        return frozenset(s.name for s in (lhs.free_symbols | rhs.free_symbols))

    eq_rows = tuple(
        EquationCheck(
            id=e.id,
            where=e.where,
            origin=e.origin,
            unit=si[e.id][0],
            ok=not si[e.id][1],
            ok_angle=not ang[e.id][1],
            failures=si[e.id][1],
            n_terms=si[e.id][2],
            failures_angle=ang[e.id][1],
            symbols=symbols(e.id),
            note=e.note,
        )
        for e in all_eqs
    )
    q_rows = []
    for q in table.quantities:
        v, va = res[False][q.symbol], res[True][q.symbol]
        q_rows.append(
            QuantityCheck(
                symbol=q.symbol,
                source=q.source,
                printed=q.printed or q.unit,
                unit=_fmt(v, angle=False),
                unit_angle=_fmt(va, angle=True),
                implied_by=q.implied_by,
                determined=not (v.powers or va.powers),
                note=q.note,
            )
        )
    misprints = []
    for q in table.quantities:
        if q.read_as is None:
            continue
        as_printed = _evaluate(parsed, ids, resolved(False, {q.symbol: q.unit}), angle=False)
        broken = [e for e in eq_rows if as_printed[e.id][1] and e.ok]
        misprints.append(
            Misprint(
                q.symbol,
                q.printed or q.unit,
                q.read_as,
                tuple(e.id for e in broken if q.symbol in e.symbols),
                tuple(e.id for e in broken if q.symbol not in e.symbols),
            )
        )
    return Result(tuple(q_rows), eq_rows, tuple(misprints))


def expression_equations(
    rows: Iterable[tuple[str, str, str]], origin: str, where: str = ""
) -> list[Equation]:
    """Equations from (id, left-hand quantity, right-hand side) in the paper-check vocabulary."""
    return [Equation(i, where or i, f"{lhs} = {rhs}", origin) for i, lhs, rhs in rows]
