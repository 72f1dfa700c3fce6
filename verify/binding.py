"""The C side of generated/manifest.json: ``ehs_binding.h``, which verify's own C includes.

verify/csrc (the simulator, the certificate batch, the timing loop, the firmware harness and
the fuzz target) is written once against roles, not prefixes: ``ROLE_LOG(step)`` names the
product build's step, whatever prefix it was generated with, and ``EHS_LOG_W1`` is the offset
of W1 in a simulator log row. This module writes those macros from the manifest into a folder
of their own (keyed by content), to be put on the include path beside generated/.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from codegen import cprint, emit, manifest
from codegen.manifest import Manifest

NAME = "ehs_binding.h"
# the rules of params_t members (codegen.parameters): finite and > 0, finite and >= 0, finite
RULES = ("positive", "nonnegative", "finite")


def text(m: Manifest) -> str:
    """The header's text for this manifest."""
    lines = [
        "/* verify's binding to generated/: which build plays which role, the sizes and the",
        " * simulator's log layout. Written by verify/binding.py from generated/manifest.json. */",
        "#ifndef EHS_BINDING_H",
        "#define EHS_BINDING_H",
        "",
        *(f'#include "{h}"' for h in m.headers),
        "",
    ]
    nets = range(1, m.networks + 1)
    for b in m.builds:
        lines.append(f"#define ROLE_{b.role.upper()}(name) {b.prefix}##name")
    lines.append(
        "/* the same with the upper-case prefix: return codes and macros (ROLE_LOG_UPPER(OK)) */"
    )
    for b in m.builds:
        lines.append(f"#define ROLE_{b.role.upper()}_UPPER(name) {b.prefix.upper()}##name")
    lines.append(
        "/* m_i of a constrained build's barrier check (its header's Checks), as initialiser */"
    )
    for b in m.builds:
        if b.barrier_margin:
            real = cprint.FLOAT if b.real == "float" else cprint.DOUBLE
            values = ", ".join(real.literal(v) for v in b.barrier_margin)
            lines.append(f"#define ROLE_{b.role.upper()}_BARRIER_MARGIN {{{values}}}")
    lines += [
        "",
        f"#define EHS_N {m.sizes['n']}",
        f"#define EHS_NYD {m.sizes['nyd']}",
        f"#define EHS_NETWORKS {m.networks}",
        *(f"#define EHS_N{j} {m.sizes[f'N{j}']}" for j in nets),
        "/* X(j) for every network j: code written once for all networks */",
        "#define EHS_FOR_NETWORKS(X) " + " ".join(f"X({j})" for j in nets),
        "/* X(1), X(2), ...: the same comma-separated, for argument lists (law's W and dW) */",
        "#define EHS_LIST_NETWORKS(X) " + ", ".join(f"X({j})" for j in nets),
        "",
        "/* params_t's members and the rule init checks for each (manifest runtime_params):",
        " * X(member, entries, rule), rule one of the EHS_RULE_* below; kb_i <= kc_i besides */",
        *(f"#define EHS_RULE_{r.upper()} {k}" for k, r in enumerate(RULES)),
        "#define EHS_PARAM_RULES(X) " + " ".join(map(_rule, m.runtime_params)),
        "",
        "/* simulator log row: offset of each column, and the row's width */",
    ]
    lines += [f"#define EHS_LOG_{col.upper()} {m.log[col][0]}" for col in m.log if col != "width"]
    lines += [f"#define EHS_LOG_WIDTH {m.log_width}", "", "#endif", ""]
    return "\n".join(lines)


def _rule(param: dict) -> str:
    """One params_t member as an X(member, entries, RULE) of EHS_PARAM_RULES."""
    if param["rule"] not in RULES:
        raise ValueError(f"params_t.{param['member']}: unknown rule {param['rule']!r}")
    return f"X({param['member']}, {param['size']}, {param['rule'].upper()})"


def write(m: Manifest, cache: str | Path) -> Path:
    """The folder holding this manifest's ehs_binding.h (written once, atomically)."""
    body = text(m)
    folder = Path(cache) / f"binding-{hashlib.sha256(body.encode()).hexdigest()[:16]}"
    if not (folder / NAME).is_file():
        emit.write({NAME: body}, folder)
    return folder


def include_dir(generated: str | Path, cache: str | Path) -> Path:
    """The binding folder for the generated/ at ``generated``, in ``cache``."""
    return write(manifest.load(generated), cache)
