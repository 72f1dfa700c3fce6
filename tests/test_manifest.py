"""generated/manifest.json is the one description of the generated interface: nothing else
spells a build prefix or a log offset, the modules import one way, a controller generated with
another prefix runs through verify as the default does, and every command refuses a generated/
that is not from its config."""

from __future__ import annotations

import ast
import dataclasses
import functools
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from codegen import emit, manifest, scenario
from codegen.__main__ import main as codegen_main
from conftest import GENERATED, MANIFEST, REPO, Compiled
from test_faults import Api, assert_error, build_of, nominal
from verify import build, cli, constraints, kernel, points, simulate
from verify import tolerances as tol

PAPER = REPO / "configs" / "paper.toml"

# ---------------------------------------------------------------------------------------------
# (a) No literal build prefix and no hard-coded log offset outside codegen/ and generated/.

SCANNED = (
    *sorted((REPO / "verify").rglob("*.py")),
    *sorted((REPO / "verify" / "csrc").rglob("*.[ch]")),
    *sorted((REPO / "tests").glob("*.py")),
)
# The default prefix in any case: every symbol, macro and file name of the default builds.
PREFIX = re.compile(re.escape(emit.DEFAULT_PREFIX), re.IGNORECASE)


def _offset_patterns(m: manifest.Manifest) -> tuple[re.Pattern, ...]:
    """Ways of indexing a simulator log row by number (N: the offset of u, z, status, W1, W2 or
    the row width): row[N], N + r1, row + N in C, and log[:, any number]."""
    numbers = sorted({m.log[c][0] for c in ("u", "z", "status", "W1", "W2")} | {m.log_width})
    n = "|".join(map(str, numbers))
    return (
        re.compile(rf"\brows?\s*\[\s*(?:{n})\b"),
        re.compile(r"\blog\w*\s*\[\s*:\s*,\s*\d"),
        re.compile(rf"\b(?:{n})\s*\+\s*[A-Za-z_(]"),
        re.compile(r"\b(?:row|log)\s*\+\s*\d"),
    )


OFFSETS = _offset_patterns(MANIFEST)
# An entry of the kernel parameter vector indexed by a number (c->k with a literal index):
# the index enum <PREFIX>K_* of each header, or codegen.parameters.KERNEL, names them.
KERNEL_INDEX = re.compile(r"(?<![\w\"'])k\s*\[\s*\d+\s*\]")


def findings(text: str) -> list[tuple[int, str, str]]:
    """(line, what, the line) for every literal prefix or log offset in ``text``."""
    found = []
    for k, line in enumerate(text.splitlines(), 1):
        if PREFIX.search(line):
            found.append((k, "build prefix", line.strip()))
        if any(p.search(line) for p in OFFSETS):
            found.append((k, "log offset", line.strip()))
        if KERNEL_INDEX.search(line):
            found.append((k, "kernel parameter index", line.strip()))
    return found


def test_no_literal_build_prefix_or_log_offset_outside_codegen():
    """verify/, its C and the tests take prefixes, file names and the log layout from the
    manifest (tests: conftest.MANIFEST; verify's C: ehs_binding.h)."""
    assert len(SCANNED) > 50
    bad = [
        f"{path.relative_to(REPO)}:{k}: {what}: {line}"
        for path in SCANNED
        for k, what, line in findings(path.read_text(encoding="utf-8"))
    ]
    assert not bad, "\n".join(bad)


def test_the_scan_flags_what_it_forbids():
    p, b = MANIFEST.build("log").prefix, MANIFEST.build("f32")
    x, w1, status = (MANIFEST.log[c][0] for c in ("x", "W1", "status"))
    planted = [
        f"lib.{p}step(c, inp, out)",
        f"getattr(lib, '{b.macro}ERR_STATE')",
        f'gen / "{b.source}"',
        f"W1 = row[{w1}:]",
        f"width = {w1} + r1 + r2",
        f"status = log[:, {status}]",
        f"x = log[:, {x}:{x + 3}]",
        f"const double *W1 = row + {w1};",
        "c.k" + "[2] *= 1.01",  # split: this file is scanned too
        "if (!((fabs(in->x[2]) * c->k" + "[12]) < c->k" + "[11])) {",
    ]
    for line in planted:
        assert findings(line), line
    clean = ["row[EHS_LOG_W1 + i]", 'log[:, m.column("W1")]', "r = rows + 7 * (k % m)",
             'f"{k[3:]} {v}"', "c->k[EHS_K_PS]"]  # fmt: skip
    assert not [line for line in clean if findings(line)]


# ---------------------------------------------------------------------------------------------
# (b) Import direction: codegen.config imports nothing of codegen, codegen nothing of verify, no
# cycle among codegen's modules (function-level imports included), and no entry point of verify
# reaches into another's private names or main.

SOURCES = sorted([*(REPO / "codegen").glob("*.py"), *(REPO / "verify").glob("*.py")])


@functools.cache
def parse(source: str) -> ast.Module:
    return ast.parse(source)


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in SOURCES}


@dataclasses.dataclass(frozen=True)
class Import:
    target: str  # the module imported from (a package's name if the name is not a module)
    name: str | None  # the name imported from it (None: ``import target``)
    bound: str  # the name it is bound to in the importing module
    line: int


def imports(module: str, source: str, modules=MODULES) -> list[Import]:
    """Every import of ``source`` (the text of ``module``), at any depth, resolved."""
    is_package = module in modules and modules[module].name == "__init__.py"
    package = module if is_package else module.rpartition(".")[0]
    found = []
    for node in ast.walk(parse(source)):
        if isinstance(node, ast.Import):
            for a in node.names:
                found.append(Import(a.name, None, a.asname or a.name.split(".")[0], node.lineno))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            for a in node.names:
                sub = f"{base}.{a.name}"
                target, name = (sub, None) if sub in modules else (base, a.name)
                found.append(Import(target, name, a.asname or a.name, node.lineno))
    return found


def graph(modules=MODULES, read=lambda p: p.read_text()) -> dict[str, set[str]]:
    """module -> the modules of ``modules`` it imports."""
    return {
        m: {i.target for i in imports(m, read(p), modules) if i.target in modules} - {m}
        for m, p in modules.items()
    }


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_codegen_config_imports_nothing_of_codegen():
    got = imports("codegen.config", MODULES["codegen.config"].read_text())
    assert not [i for i in got if i.target.split(".")[0] == "codegen"], got


def test_codegen_imports_nothing_of_verify():
    bad = [
        f"{m}:{i.line}: {i.target}"
        for m, p in MODULES.items()
        if m.split(".")[0] == "codegen"
        for i in imports(m, p.read_text())
        if i.target.split(".")[0] == "verify"
    ]
    assert not bad


def test_codegen_modules_import_without_a_cycle():
    edges = graph()
    codegen = {m: {t for t in e if t.split(".")[0] == "codegen"} for m, e in edges.items()}
    codegen = {m: e for m, e in codegen.items() if m.split(".")[0] == "codegen"}
    assert len(codegen) >= 10 and any(codegen.values())
    assert cycles(codegen) == []


def test_no_module_of_codegen_or_verify_imports_in_a_cycle():
    """The whole house, function-level imports included: config -> codegen -> verify."""
    edges = graph()
    assert {m.split(".")[0] for m in edges} >= {"codegen", "verify"}
    assert cycles(edges) == []


def entry_points(modules=MODULES, read=lambda p: p.read_text()) -> set[str]:
    """verify's modules with a top-level ``main``."""
    return {
        m
        for m, p in modules.items()
        if m.split(".")[0] == "verify"
        and any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in parse(read(p)).body)
    }


def _private(name: str) -> bool:
    return name == "main" or (name.startswith("_") and not name.endswith("__"))


def reaches_into(modules=MODULES, read=lambda p: p.read_text()) -> list[str]:
    """Every use, by an entry point, of another entry point's main or private names: imported
    by name, or as an attribute of the imported module."""
    points_ = entry_points(modules, read)
    bad = []
    for m in sorted(points_):
        source = read(modules[m])
        found = imports(m, source, modules)
        aliases = {}
        for i in found:
            if i.target in points_ and i.target != m:
                if i.name is None:
                    aliases[i.bound] = i.target
                elif _private(i.name):
                    bad.append(f"{m}:{i.line}: from {i.target} import {i.name}")
        for node in ast.walk(parse(source)):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in aliases
                and _private(node.attr)
            ):
                bad.append(f"{m}:{node.lineno}: {aliases[node.value.id]}.{node.attr}")
    return bad


def test_entry_points_do_not_reach_into_each_other():
    assert {"verify.__main__", "verify.firmware", "verify.campaign"} <= entry_points()
    assert reaches_into() == []


def test_the_import_checks_can_fail():
    """Planted: a cycle codegen.a -> codegen.b -> codegen.a (the second a function-level
    import), and entry points using another's private function and main."""
    texts = {
        "codegen.a": "from codegen import b\n",
        "codegen.b": "def f():\n    from codegen.a import g\n",
        "verify.one": "from verify.two import _helper\n\ndef main():\n    pass\n",
        "verify.three": "from verify import two\n\ndef main():\n    two.main()\n",
        "verify.two": "def _helper():\n    pass\n\ndef main():\n    pass\n",
    }
    fake = {m: Path(f"/{m.replace('.', '/')}.py") for m in texts}
    read = {p: texts[m] for m, p in fake.items()}.__getitem__
    assert cycles(graph(fake, read)) == [["codegen.a", "codegen.b"]]
    assert reaches_into(fake, read) == [
        "verify.one:1: from verify.two import _helper",
        "verify.three:4: verify.two.main",
    ]


# ---------------------------------------------------------------------------------------------
# (c) Another prefix, end to end: generated, built and driven through its own manifest.

OTHER_PREFIX = "pump_ctl"


@pytest.fixture(scope="module")
def pump(tmp_path_factory) -> Compiled:
    out = tmp_path_factory.mktemp("pump") / "generated"
    args = ["generate", "--config", str(PAPER), "--out", str(out), "--prefix", OTHER_PREFIX]
    assert codegen_main(args) == 0
    ffi, lib = build.build(out, tmp_path_factory.mktemp("pump-cffi"))
    return Compiled(ffi, lib, build.manifest_of(lib))


@pytest.mark.slow
def test_the_other_prefix_changes_names_only(pump):
    m = pump.manifest
    assert m.roles == MANIFEST.roles
    for ours, theirs in zip(MANIFEST.builds, m.builds, strict=True):
        assert theirs.prefix.startswith(f"{OTHER_PREFIX}_") and theirs.prefix != ours.prefix
        assert (theirs.real, theirs.barrier) == (ours.real, ours.barrier)
    same = ("sizes", "log", "kernel_params", "runtime_params", "plant", "lyapunov", "config")
    assert {k: getattr(m, k) for k in same} == {k: getattr(MANIFEST, k) for k in same}
    assert simulate.prefix_of(pump.lib, "f32") == m.build("f32").prefix


@pytest.mark.slow
def test_the_other_prefix_computes_the_same_law(pump, compiled, cfg):
    """Its double builds against CasADi and the reference (tolerances of verify), bit for bit
    the default build's; its float build within F32_VS_DOUBLE of its double one."""
    pts = points.sample(cfg, 2000, seed=5)
    for b in pump.manifest.builds:
        if b.real != "double":
            continue
        c = kernel.evaluate_c(pump.ffi, pump.lib, b.prefix, cfg, pts)
        assert np.all(c["status"] == getattr(pump.lib, f"{b.macro}OK"))
        cas = kernel.evaluate_casadi(cfg, pts, b.barrier)
        ref = kernel.evaluate_reference(cfg, pts, b.barrier)
        default = kernel.evaluate_c(compiled.ffi, compiled.lib, MANIFEST.build(b.role).prefix,
                                    cfg, pts)  # fmt: skip
        for o in kernel.OUTPUTS:
            assert tol.normwise_error(c[o], cas[o]) <= tol.C_VS_CASADI, (b.role, o)
            assert tol.normwise_error(c[o], ref[o]) <= tol.C_VS_REFERENCE, (b.role, o)
            np.testing.assert_array_equal(c[o], default[o])
    p32 = kernel.as_float32(pts)
    c64 = kernel.evaluate_c(pump.ffi, pump.lib, pump.manifest.build("log").prefix, cfg, p32)
    c32 = kernel.evaluate_c(pump.ffi, pump.lib, pump.manifest.build("f32").prefix, cfg, p32)
    assert max(tol.normwise_error(c32[o], c64[o]) for o in kernel.OUTPUTS) <= tol.F32_VS_DOUBLE


@pytest.fixture(scope="module")
def unlimited(cfg):
    """The shipped config without its valve limit (as tests/test_faults.py uses it)."""
    return dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, u_max=0.0))


@pytest.mark.slow
@pytest.mark.parametrize("role", [b.role for b in MANIFEST.builds if b.constrained])
def test_the_other_prefix_handles_faults(pump, unlimited, role):
    cfg = unlimited
    api = Api(pump.ffi, pump.lib, build_of(pump.manifest.build(role)))
    assert set(simulate.status_names(pump.lib, api.build.prefix).values()) >= {
        "OK",
        "ERR_NONFINITE",
        "ERR_STATE",
        "ERR_PARAM",
    }
    c = api.new(cfg)
    x, yd = nominal(cfg)
    assert api.step(c, x, yd).status == api.code("OK")
    x[1] = math.nan
    assert_error(api, api.step(c, x, yd), "ERR_NONFINITE")
    x, yd = nominal(cfg)
    x[1] = 1.5 * cfg.kc[1]
    assert_error(api, api.step(c, x, yd), "ERR_STATE")
    p = api.params(cfg)
    p.kb[0] = float(np.nextafter(api.build.real(p.kc[0]), api.build.real(math.inf)))
    refused = api.instance()
    assert api.init(refused, p) == api.code("ERR_PARAM")
    assert_error(api, api.step(refused, *nominal(cfg)), "ERR_PARAM")


@pytest.mark.slow
def test_the_other_prefix_closes_the_loop_like_the_default(pump, compiled, cfg):
    for role in ("log", "f32"):
        theirs = simulate.closed_loop(pump.ffi, pump.lib, cfg, barrier=role, duration=0.05)
        ours = simulate.closed_loop(compiled.ffi, compiled.lib, cfg, barrier=role, duration=0.05)
        assert theirs.faults == 0 and constraints.constraints_held(cfg, theirs)[0]
        for field in ("x", "u", "z", "W1", "W2", "status"):
            np.testing.assert_array_equal(getattr(theirs, field), getattr(ours, field))


# ---------------------------------------------------------------------------------------------
# (d) The guard: generated/ from another config is refused (exit 2, one line naming both configs
# and the command that regenerates it, no traceback, nothing written); verification-only values
# do not make it stale; a hand-edited file does.


def rbf_sections(n: int, kc2: float, kc3: float) -> str:
    """[rbf.s1] and [rbf.s2] with n nodes spread evenly over +-kc, each width the spacing."""
    o, q = np.linspace(-kc2, kc2, n), np.linspace(-kc3, kc3, n)
    w2, w3 = float(o[1] - o[0]), float(q[1] - q[0])
    pairs = [[float(a), float(b)] for a, b in zip(o, q, strict=True)]
    return (
        f"[rbf.s1]\ncentres = {[float(v) for v in o]}\nwidth = {w2!r}\n\n"
        f"[rbf.s2]\ncentres = {pairs}\nwidths = [{w2!r}, {w3!r}]\n\n"
    )


def edited(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def seven_nodes(text: str, cfg) -> str:
    start, end = text.index("[rbf.s1]"), text.index("[[reference.terms]]")
    text = text[:start] + rbf_sections(7, cfg.kc[1], cfg.kc[2]) + text[end:]
    text = re.sub(r"^W1 = .*$", f"W1 = {[*cfg.initial.W1, 1.0, 2.0]}", text, flags=re.M)
    return re.sub(r"^W2 = .*$", f"W2 = {[*cfg.initial.W2, 3.0, 4.0]}", text, flags=re.M)


OTHER_CONFIGS = {
    "seven_nodes": seven_nodes,
    "ts_10ms": lambda text, cfg: edited(text, "Ts = 5.0e-5", "Ts = 0.01"),
}


@pytest.fixture(scope="module")
def other(cfg, tmp_path_factory) -> dict[str, Path]:
    """{name: a generated/ from a copy of paper.toml so changed}; the copies are <name>.toml."""
    folders = {}
    for name, change in OTHER_CONFIGS.items():
        root = tmp_path_factory.mktemp(name)
        path = root / f"{name}.toml"
        path.write_text(change(PAPER.read_text(), cfg))
        emit.write(emit.render(scenario.load(path)), root / "generated")
        folders[name] = root / "generated"
    m = manifest.load(folders["seven_nodes"])
    assert m.sizes["N1"] == m.sizes["N2"] == 7 and m.log_width == MANIFEST.log_width + 4
    assert manifest.load(folders["ts_10ms"]).sizes == MANIFEST.sizes
    return folders


def refused(module: str, generated: Path, tmp_path: Path, *extra: str) -> str:
    """Run ``python -m module`` on paper.toml and ``generated`` in an empty folder; assert it
    refused as cli.py promises and wrote nothing; return its one line."""
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    args = [sys.executable, "-m", module, "--config", str(PAPER), "--generated", str(generated)]
    proc = subprocess.run([*args, *extra], cwd=cwd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == cli.USAGE, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert list(cwd.iterdir()) == []  # it refused before doing any work
    return lines[0]


def names_both(line: str, name: str) -> bool:
    return f"{name}.toml" in line and str(PAPER) in line and names_the_fix(line)


def names_the_fix(message: str) -> bool:
    """`make generate CONFIG=...` for generated/, `python -m codegen generate ...` elsewhere."""
    return "make generate" in message or "python -m codegen generate" in message


@pytest.mark.slow
@pytest.mark.parametrize("name", list(OTHER_CONFIGS))
def test_verify_refuses_a_generated_from_another_config(other, tmp_path, name):
    line = refused("verify", other[name], tmp_path, "--quick")
    assert names_both(line, name), line


SLOW_TO_IMPORT = pytest.mark.slow  # a second or two of imports before the guard runs


@pytest.mark.parametrize(
    "module",
    [
        "verify.firmware",
        pytest.param("verify.campaign", marks=SLOW_TO_IMPORT),
        pytest.param("verify.bench", marks=SLOW_TO_IMPORT),
        "verify.sampling",
        "verify.fuzz",
    ],
)
def test_every_command_refuses_a_generated_from_another_config(other, tmp_path, module):
    line = refused(module, other["seven_nodes"], tmp_path)
    assert names_both(line, "seven_nodes"), line


def test_cli_load_refuses_in_process(other, capsys):
    for name, folder in other.items():
        with pytest.raises(SystemExit) as stop:
            cli.load(PAPER, folder)
        assert stop.value.code == cli.USAGE
        assert names_both(capsys.readouterr().err, name)


VERIFICATION_ONLY = {
    "simulation.duration": lambda t: edited(t, "duration = 10.0", "duration = 2.5"),
    "implementation": lambda t: edited(
        edited(edited(t, "delay = 1.0", "delay = 0.5"), "seed = 1\n", "seed = 5\n"),
        "encoder_counts = 131072",
        "encoder_counts = 0",
    ),
    "initial.x": lambda t: re.sub(
        r"^x = \[.*\]$", "x = [0.03490658503988659, 0.2, 80.0]", t, count=1, flags=re.M
    ),
}


@pytest.fixture(scope="module")
def rendered(cfg) -> dict[str, str]:
    return emit.render(cfg)


def without_verification_digest(text: str) -> dict:
    d = json.loads(text)
    del d["config"]["verification_digest"]
    return d


@pytest.mark.drift  # fails on any byte change of generated/
@pytest.mark.parametrize("change", list(VERIFICATION_ONLY))
def test_verification_only_values_leave_the_c_as_it_is(cfg, rendered, tmp_path, change):
    path = tmp_path / PAPER.name  # the same name: the banner of the C carries it
    path.write_text(VERIFICATION_ONLY[change](PAPER.read_text()))
    changed = scenario.load(path)
    assert changed != cfg
    files = emit.render(changed)
    assert sorted(files) == sorted(rendered)
    for name, text in files.items():
        if name == manifest.NAME:
            assert without_verification_digest(text) == without_verification_digest(rendered[name])
            assert json.loads(text)["config"] != json.loads(rendered[name])["config"]
        else:
            assert text == rendered[name], name
    committed = manifest.load(GENERATED)  # now, not at collection: others may regenerate
    assert manifest.require(GENERATED, changed, path) == committed
    assert cli.load(path, GENERATED)[1] == committed


@pytest.fixture
def copy(tmp_path) -> Path:
    folder = tmp_path / "generated"
    shutil.copytree(GENERATED, folder)
    return folder


@pytest.mark.drift  # fails on any byte change of generated/
def test_a_copy_of_generated_passes_the_guard(copy, cfg):
    assert manifest.require(copy, cfg, PAPER) == manifest.load(copy)


@pytest.mark.drift  # fails on any byte change of generated/
@pytest.mark.parametrize("role", MANIFEST.roles)
def test_a_hand_edited_file_is_refused(copy, cfg, role):
    source = copy / MANIFEST.build(role).source
    with source.open("a") as fh:
        fh.write("/* hand edit */\n")
    with pytest.raises(manifest.StaleError, match="changed since it was generated") as e:
        manifest.require(copy, cfg, PAPER)
    assert str(source) in str(e.value) and names_the_fix(str(e.value))


def test_a_missing_file_or_manifest_is_refused(copy, cfg):
    (copy / MANIFEST.plant["header"]).unlink()
    with pytest.raises(manifest.StaleError, match="missing"):
        manifest.require(copy, cfg, PAPER)
    (copy / manifest.NAME).unlink()
    with pytest.raises(manifest.StaleError, match=r"no manifest\.json"):
        manifest.require(copy, cfg, PAPER)


def test_a_manifest_of_another_generator_is_refused(copy, cfg):
    d = json.loads((copy / manifest.NAME).read_text())
    d["generator"]["casadi"] = "0.0.0"
    (copy / manifest.NAME).write_text(json.dumps(d))
    with pytest.raises(manifest.StaleError, match=re.escape("with CasADi 0.0.0;")):
        manifest.require(copy, cfg, PAPER)
