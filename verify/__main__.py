"""``python -m verify``: every check of the compiled controller, one table, and the report.

Writes ``verification.md`` with ``figures/*.png`` into ``--out`` (deterministic: no timings;
``make verify``: build/report, ``make docs``: docs), and ``verification.html`` (self-contained,
figures embedded) with ``verification.json`` (every number, the runs' timings, the figures'
data) into ``--data`` (build/report, never docs/). Exits 1 if any check fails, 2 if the C
cannot be built or the config is invalid.
"""

from __future__ import annotations

import base64
import concurrent.futures as cf
import dataclasses
import html
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from codegen import config, manifest
from codegen.chain_config import ChainConfig
from verify import ablation, build, chain_verify, cli, constraints, figures, report, sampling


def _result(r: report.Row) -> str:
    return "info" if r.ok is None else ("pass" if r.ok else "FAIL")


def table_text(rep: report.Report) -> str:
    w = max(len(r.quantity) for r in rep.rows)
    lines, section = [], None
    for r in rep.rows:
        if r.section != section:
            section = r.section
            lines.append(f"\n{section}")
        lines.append(
            f"  {r.quantity:<{w}}  {report.fmt(r.value):>11}  {report.fmt(r.bound):>11}  "
            f"{report.fmt(r.margin):>11}  {_result(r):<4}  {r.note}"
        )
    head = f"  {'quantity':<{w}}  {'value':>11}  {'bound':>11}  {'margin':>11}  result"
    return head + "\n".join(lines)


def findings(cfg: config.Config, rep: report.Report) -> list[str]:
    """Plain statements of what the runs showed, each with its numbers."""
    A, ct = rep.lyap, cfg.controller
    K = A.constants
    best = K.best
    studied = [r.b_over_a for r in K.node_study]
    rx, rz = rep.runs["zoh"].ratios(cfg.kc, ct.kb)
    zoh = rep.runs["zoh"]
    held, _ = constraints.constraints_held(cfg, zoh)
    ratios = (
        f"max|x_i|/kc_i = {rx[0]:.3f}, {rx[1]:.3f}, {rx[2]:.3f}; max|z_i|/kb_i = {rz[0]:.3f},"
        f" {rz[1]:.3f}, {rz[2]:.3f}"
    )
    out = [
        (
            f"The compiled controller keeps every state inside its bound over"
            f" {cfg.simulation.duration:g} s under the implementation model"
            f" ({report.implementation_text(cfg)}): {ratios}. x2 comes closest because the"
            f" reference's own speed peaks at {cfg.reference.bounds[1] / cfg.kc[1]:.3f} kc2."
            if held
            else f"The compiled controller does NOT keep every bound over"
            f" {cfg.simulation.duration:g} s under the implementation model"
            f" ({report.implementation_text(cfg)}): {ratios}; {zoh.faults} samples with an error"
            " status (the closed-loop rows name the first)."
        ),
        "The certificate's identity (dV/dt along the true continuous closed loop equals the"
        " derivation's exact prediction) holds to "
        + "; ".join(
            f"{r.value:.3g}"
            for r in rep.rows
            if r.section.startswith("Lyapunov") and "identity" in r.quantity
        )
        + " of max|dV/dt|: this is the check, and it fails for every misprint of (34). (37) and"
        " (42) then hold for any W* by Young's inequality, so their margins are reported but are"
        " not further evidence.",
        f"With W* the minimiser of b and eps_bar_i proven over |x2| <= kc2, |x3| <= kc3:"
        f" b = {best.b:.4g} (W* = 0: {K.choices['zero'].b:.4g}), of which eps_bar2^2/2 is"
        f" {best.terms['eps_bar2^2/2'] / best.b:.0%} and tau2 |W2*|^2/2 and tau1 |W1*|^2/2"
        f" {best.terms['(tau1 |W1*|^2 + tau2 |W2*|^2)/2'] / best.b:.0%}; a = {K.a:.4g} 1/s,"
        f" b/a = {best.b_over_a:.4g}. (45) is "
        + (
            "vacuous: its bound is kb1 itself. For it to bound |z1| by"
            f" {K.requirement.fraction:g} kb1, b/a must be <= {K.requirement.b_over_a_max:.4g};"
            f" the gain-free |W1*|^2/2 term keeps b >= {K.requirement.b1_floor:.4g} for any W1*,"
            f" so min c_i would have to be >= {K.requirement.c_min_needed:.4g} 1/s (the config:"
            f" {K.requirement.c_min:g}). More nodes do not help: b/a stays within"
            f" {min(studied):.3g}-{max(studied):.3g} for"
            f" {', '.join(sorted({str(r.nodes) for r in K.node_study}, key=int))} nodes."
            if best.vacuous
            else f"{best.z1_bound:.4g} rad against kb1 = {K.kb1:.4g} rad."
        ),
    ]
    P = rep.proof
    if P is not None:
        S, SK = P.regions
        b1, b2 = P.bound("sup|alpha1|", S.name), P.bound("sup|alpha2|", S.name)
        u = P.bound("sup|u|", SK.name)
        fails = [f"x{t.state}" for t in P.theorem if t.holds is False]
        sqrt_s = [z for z in P.nonzero if z.set_name == S.name and z.holds is False]
        out.append(
            f"Proven by interval arithmetic (outward rounding, branch and bound) over {S.name}"
            f" (|z_i| <= {P.rho:g} kb_i, the reference bounds, the forward-invariant weight box):"
            f" B1 = sup|alpha1| <= {b1.upper_proven:.6g} rad/s, B2 = sup|alpha2| <="
            f" {b2.upper_proven:.6g} rad/s^2; over {SK.name} (also |x_i| <= kc_i, where the C"
            f" runs) sup|u| <= {u.upper_proven:.4g} V (found {u.lower_found:.4g} V; u_max ="
            f" {ct.u_max:g} V) and every divisor and sqrt argument stays away from zero. The"
            " theorem's kc_i >= kb_i + B_(i-1) "
            + (f"does not hold for {', '.join(fails)}: its state-constraint guarantee does not"
               " cover this configuration, and the state bounds rest on simulation"
               if fails else "holds for every i")
            + (
                f"; on {S.name} alone g's sqrt argument can go negative (x3 beyond the supply):"
                " the law is undefined on part of the theorem's own set."
                if sqrt_s
                else "."
            )
        )  # fmt: skip
    m = rep.ts_map
    if m is not None:
        d = cfg.implementation.delay
        rates = "; ".join(
            f"{m.largest_ts(dd) * 1e3:.4g} ms ({1 / m.largest_ts(dd) / 1e3:.3g} kHz) with a delay"
            f" of {dd:g} sample{'' if dd == 1 else 's'}"
            for dd in m.delays
        )
        need = m.largest_ts(d) if d in m.delays else math.nan
        out.append(
            f"Sample-time map over {len(m.grid)} grid Ts (refined below the first low margin),"
            f" {len(m.plants)} plants: the largest Ts below which every Ts run keeps every"
            f" constraint with a margin >= {sampling.MIN_MARGIN:g} is {rates}. The configured Ts ="
            f" {ct.Ts * 1e3:g} ms with {d:g} sample of delay "
            + (
                f"leaves a factor {need / ct.Ts:.2f}."
                if ct.Ts <= need
                else f"does NOT hold: it exceeds {need * 1e3:.4g} ms."
            )
        )
    if rep.ablation:
        by = {o.variant: o for o in rep.ablation}
        change = max(
            abs(1 - by[v].tracking_rms / by["derived"].tracking_rms)
            for v in ("networks off", "adaptation off")
        )
        out.append(
            "Ablations in the default scenario: "
            + "; ".join(
                f"{o.variant} {'holds' if o.held else 'breaks a bound'}"
                f" (RMS z1 {math.degrees(o.tracking_rms):.3g} deg)"
                for o in rep.ablation
            )
            + ". "
            + (
                "Switching the networks off or freezing the weights changes the RMS tracking"
                f" error by at most {change:.1%}"
                + (
                    ": here the robust terms and the gains, not the networks, do the work."
                    if change < ablation.MEASURABLE
                    else "."
                )
            )
        )
    if rep.search is not None:
        f = rep.search
        t = f.tally()
        broken = t["only the quadratic held"] + t["both broke"]
        out.append(
            f"Scenario search ({f.scenarios} admissible scenarios: reference, disturbance,"
            " friction, leakage, initial errors up to 0.9 kb): the derived controller itself"
            f" broke a bound in {broken}"
            + (f" ({'; '.join(f'{v} {k}' for k, v in f.derived_faults().items())})"
               if broken else "")
            + f"; both it and the normalised quadratic held in {t['both held']}; only the"
            f" barrier held in {t['only the barrier held']}"
            + (f" (e.g. {f.barrier_cases[0].describe()})" if f.barrier_cases else "")
            + f", only the quadratic in {t['only the quadratic held']}. Adaptation lowered the"
            f" RMS tracking error by >= {ablation.MEASURABLE:.0%} in"
            f" {len(f.adaptation_cases)}"
            + (f" (largest reduction seen {f.best_adaptation_gain:+.1%})."
               if np.isfinite(f.best_adaptation_gain) else ".")
        )  # fmt: skip
    for label in ("with the valve limit", "without a valve limit"):
        tr = rep.runs[f"quad {label}"]
        rq, _ = tr.ratios(cfg.kc, ct.kb)
        broken = [f"x{i + 1} ({rq[i]:.3f} kc{i + 1})" for i in range(3) if rq[i] >= 1]
        out.append(
            f"The comparison controller (quadratic V, same gains), {label}: "
            + (
                f"exceeds the bounds of {', '.join(broken)}"
                if broken
                else "stays inside every bound"
            )
            + f"; max|u| = {np.abs(tr.u).max():.4g} V."
        )
    return out


def markdown(
    cfg: config.Config, rep: report.Report, figs: dict[str, bytes], quick: bool = False
) -> str:
    lines = [
        "# Verification report",
        "",
        *(
            [
                "**A smoke run (`--quick`): shortened maps and search; not the report's numbers.**",
                "",
            ]
            if quick
            else []
        ),
        f"Scenario `configs/{cfg.name}.toml` (config sha256 `{cfg.digest()[:16]}`), written by"
        " `python -m verify` (`make verify` into build/report/, `make docs` into docs/). Every",
        "number below comes from that run; its run times are in `verification.html` and"
        " `verification.json` (build/report/), not here.",
        "",
        "## Findings",
        "",
        *[f"- {f}" for f in findings(cfg, rep)],
        "",
        "## Checks",
    ]
    section = None
    for r in rep.rows:
        if r.section != section:
            section = r.section
            lines += [
                "",
                f"### {section}",
                "",
                "| quantity | value | bound | margin | result | note |",
                "|---|---:|---:|---:|---|---|",
            ]
        lines.append(
            f"| {r.quantity.replace('|', '&#124;')} | {report.fmt(r.value)} |"
            f" {report.fmt(r.bound)} | {report.fmt(r.margin)} | {_result(r)} | {r.note} |"
        )
    lines += ["", "## Figures"]
    caption = figures.captions(cfg, rep)
    for name in figs:
        lines += ["", f"![{name}](figures/{name})", "", caption.get(name, name)]
    return "\n".join(lines) + "\n"


def html_page(cfg: config.Config, rep: report.Report, figs: dict[str, bytes]) -> str:
    rows = "".join(
        f"<tr class='{_result(r).lower()}'><td>{html.escape(r.section)}</td>"
        f"<td>{html.escape(r.quantity)}</td><td>{report.fmt(r.value)}</td><td>{report.fmt(r.bound)}</td>"
        f"<td>{report.fmt(r.margin)}</td><td>{_result(r)}</td><td>{html.escape(r.note)}</td></tr>"
        for r in rep.rows
    )
    caption = figures.captions(cfg, rep)
    imgs = "".join(
        f"<figure><img alt='{n}' src='data:image/png;base64,{base64.b64encode(b).decode()}'>"
        f"<figcaption>{n}: {html.escape(caption.get(n, ''))}</figcaption></figure>"
        for n, b in figs.items()
    )
    timing = "".join(f"<li>{html.escape(k)}: {v:.2f} s</li>" for k, v in rep.timings.items())
    items = "".join(f"<li>{html.escape(f)}</li>" for f in findings(cfg, rep))
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>Verification report</title>"
        "<style>body{font:14px sans-serif;margin:2em;max-width:1100px}"
        "table{border-collapse:collapse}td{border:1px solid #ccc;padding:2px 6px}"
        "tr.fail{background:#fdd}tr.info{color:#555}img{max-width:100%}</style></head><body>"
        f"<h1>Verification report: {html.escape(cfg.name)}.toml</h1>"
        f"<h2>Findings</h2><ul>{items}</ul><h2>Checks</h2><table><tr><th>section</th>"
        "<th>quantity</th><th>value</th><th>bound</th><th>margin</th><th>result</th>"
        f"<th>note</th></tr>{rows}</table><h2>Run times</h2><ul>{timing}</ul>"
        f"<h2>Figures</h2>{imgs}</body></html>"
    )


def json_data(cfg: config.Config, rep: report.Report) -> dict:
    def series(tr, stride: int = 10) -> dict:
        s = slice(None, None, stride)
        return {
            "t": tr.t[s].tolist(),
            "x": tr.x[s].tolist(),
            "yd": tr.yd[s, 0].tolist(),
            "u": tr.u[s].tolist(),
            "z": tr.z[s].tolist(),
            **{f"W{j}_norm": np.linalg.norm(W[s], axis=1).tolist() for j, W in enumerate(tr.W, 1)},
        }

    A = rep.lyap
    return {
        "config": cfg.name,
        "config_sha256": cfg.digest(),
        "c_sha256": manifest.c_digest(cfg),  # what generated/manifest.json records
        "verification_sha256": manifest.verification_digest(cfg),
        "checks": [
            {
                "section": r.section,
                "quantity": r.quantity,
                "value": None if r.value is None else float(r.value),
                "bound": r.bound,
                "margin": r.margin,
                "result": _result(r),
                "note": r.note,
            }
            for r in rep.rows
        ],
        "lyapunov": {
            "a": A.a,
            "b": A.b,
            "eps_bar": A.eps_bar,
            "d_bar": A.d_bar,
            "W1_star": A.W1s.tolist(),
            "W2_star": A.W2s.tolist(),
            "z1_bound_final": A.z1_bound_final,
            "kb1": A.kb1,
            "vacuous": A.vacuous,
            "constants": A.constants.as_dict(),
        },
        "implementation": dataclasses.asdict(cfg.implementation),
        "ts_map": None
        if rep.ts_map is None
        else {
            "plants": list(rep.ts_map.plants),
            "points": [dataclasses.asdict(p) for p in rep.ts_map.points],
            "largest_ts": {f"{d:g}": rep.ts_map.largest_ts(d) for d in rep.ts_map.delays},
        },
        "proven_bounds": None
        if rep.proof is None
        else {
            "rho": rep.proof.rho,
            "premises": rep.proof.premises,
            "regions": [dataclasses.asdict(r) for r in rep.proof.regions],
            "bounds": [dataclasses.asdict(b) for b in rep.proof.bounds],
            "nonzero": [dataclasses.asdict(z) for z in rep.proof.nonzero],
            "theorem": [dataclasses.asdict(t) for t in rep.proof.theorem],
            "seconds": rep.proof.seconds,
        },
        "ablation": [
            {**dataclasses.asdict(o), "scenario": o.scenario.describe()} for o in rep.ablation
        ],
        "search": None
        if rep.search is None
        else {
            "scenarios": rep.search.scenarios,
            "seed": rep.search.seed,
            "barrier_cases": [sc.describe() for sc in rep.search.barrier_cases],
            "adaptation_cases": [sc.describe() for sc in rep.search.adaptation_cases],
            "best_adaptation_gain": rep.search.best_adaptation_gain,
        },
        "timings_s": rep.timings,
        "figures_data (every 10th sample)": {k: series(v) for k, v in rep.runs.items()},
    }


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("python -m verify", __doc__)
    cli.scenario_options(ap)
    ap.add_argument("--points", type=cli.count, default=10_000, help="back-to-back sample points")
    ap.add_argument(
        "--cache", type=Path, default=None, help="cffi build folder; None: the user cache"
    )
    ap.add_argument(
        "--workers", type=cli.count, default=os.cpu_count(), help="processes for the maps"
    )
    ap.add_argument(
        "--map-points",
        type=cli.count,
        default=sampling.TS_POINTS,
        help="Ts grid of the sample-time map (>= 2)",
    )
    ap.add_argument("--scenarios", type=cli.count, default=40, help="drawn by the ablation search")
    ap.add_argument(
        "--bounds-seconds", type=cli.positive, default=30.0, help="budget of the proofs [s]"
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="a smoke run for the tests: 3 map points, nominal plant, 2 search scenarios, 5 s of"
        " proofs, no misprint builds (its numbers are not the report's)",
    )
    ap.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        default=Path("build/report"),
        help="folder of verification.md and figures/ (`make docs`: docs)",
    )
    ap.add_argument(
        "--data",
        type=Path,
        metavar="DIR",
        default=Path("build/report"),
        help="folder of verification.html and verification.json (run times included)",
    )
    args = ap.parse_args(argv)
    if args.map_points < 2:
        ap.error(f"argument --map-points: {args.map_points}: must be an integer >= 2")
    t0 = time.perf_counter()
    cfg, man = cli.load(args.config, args.generated)
    cli.output_folders(args.out, args.data)  # before the runs, not after
    try:
        print(f"building {args.generated} with cffi ...", flush=True)
        ffi, lib = build.build(args.generated, args.cache)
    except (ValueError, build.BuildError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if isinstance(cfg, ChainConfig):  # a plant other than the paper's: the checks of any chain
        failed = chain_verify.run(ffi, lib, cfg, man, args.out, min(args.points, 400))
        print(f"wall time {time.perf_counter() - t0:.1f} s")
        return 1 if failed else 0
    print("running the checks:", flush=True)
    cache = args.cache or build.default_cache()
    with cf.ProcessPoolExecutor(args.workers) as executor:
        rep = report.build(
            ffi,
            lib,
            cfg,
            progress=lambda s: print(s, flush=True),
            n_points=args.points,
            executor=executor,
            generated=args.generated.resolve(),
            cache=Path(cache).resolve(),
            map_points=3 if args.quick else args.map_points,
            map_plants=("nominal",) if args.quick else sampling.REPORT_PLANTS,
            search_scenarios=2 if args.quick else args.scenarios,
            bounds_seconds=5.0 if args.quick else args.bounds_seconds,
            misprints=not args.quick,
            workers=args.workers,
        )
    print("drawing the figures ...", flush=True)
    figs = figures.render(cfg, rep)
    rep.timings["total"] = time.perf_counter() - t0

    print(table_text(rep))
    data = json_data(cfg, rep)
    # what verify.firmware checks before it takes the map's requirement from this file
    data["quick"] = args.quick  # a smoke run's map is not the requirement
    data["generated_files"] = man.files  # sha256 of each file of the C that was verified
    try:
        (args.out / "figures").mkdir(exist_ok=True)
        for name, png in figs.items():
            (args.out / "figures" / name).write_bytes(png)
        (args.out / "verification.md").write_text(markdown(cfg, rep, figs, args.quick))
        (args.data / "verification.html").write_text(html_page(cfg, rep, figs))
        (args.data / "verification.json").write_text(json.dumps(data, indent=1))
    except OSError as e:
        raise cli.fail(f"cannot write the report: {e}") from None
    print(
        f"\nwrote {args.out / 'verification.md'}, {args.out / 'figures'}/,"
        f" {args.data / 'verification.html'}, {args.data / 'verification.json'}"
    )
    print(f"wall time {rep.timings['total']:.1f} s")
    failed = len(rep.failed)
    checks = sum(r.ok is not None for r in rep.rows)
    print(f"{checks - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
