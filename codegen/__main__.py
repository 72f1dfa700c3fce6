"""Command line: ``python -m codegen generate|check|inspect`` (``--help`` for each).

Exit status: 0 done, 1 ``check`` found a difference, 2 bad input or usage (one message, no
traceback).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from codegen import backstepping, config, design, emit, inspect, manifest, output, scenario
from codegen.chain_config import ChainConfig
from codegen.config import BARRIERS

DEFAULT_CONFIG = Path("configs/paper.toml")


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """``--help`` that names every option's default once (as ``verify.cli.Formatter``)."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default is None or "default" in text:
            return text
        return super()._get_help_string(action)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m codegen", description=__doc__, formatter_class=_Formatter
    )
    sub = ap.add_subparsers(dest="command", required=True)
    for name, text in (
        ("generate", "write the C files"),
        ("check", "regenerate into a temporary folder; fail on any difference"),
    ):
        p = sub.add_parser(name, help=text, description=text, formatter_class=_Formatter)
        p.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="scenario TOML")
        p.add_argument(
            "--out",
            type=Path,
            metavar="DIR",
            default=None,
            help="output folder (the C, the headers and manifest.json); default: generated/"
            " for configs/paper.toml, else generated/<config name>/",
        )
        p.add_argument(
            "--prefix",
            default=None,
            help="symbol and file prefix of the controllers (default: the chain's, ehs_ctrl"
            " for the EHS)",
        )
    text = "print named expressions of the derivation"
    p = sub.add_parser("inspect", help=text, description=text, formatter_class=_Formatter)
    p.add_argument("names", nargs="*", help="expressions to print (none: list the names)")
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="scenario TOML")
    p.add_argument("--format", choices=inspect.FORMATS, default="text", help="how to print")
    p.add_argument(
        "--barrier", choices=BARRIERS, default=None, help="Lyapunov functions; None: the config's"
    )
    p.add_argument("--no-simplify", action="store_true", help="CSE only, no sympy.simplify")
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        default=None,
        help="also write derivation.md (LaTeX, every term) into this folder (`make docs`: docs)",
    )
    args = ap.parse_args(argv)
    try:
        cfg = scenario.load(args.config)
        if args.command == "inspect":
            return _inspect(cfg, args)
        if args.out is None:
            args.out = manifest.default_folder(args.config)
        prefix = design.of(cfg).chain.prefix if args.prefix is None else args.prefix
        if args.command == "check" and args.prefix is None:
            try:  # a --prefix folder is checked with its own prefix
                prefix = manifest.load(args.out).build("log").prefix.rstrip("_")
            except manifest.StaleError:
                pass
        try:
            files = emit.render(cfg, prefix=prefix)
        except ValueError as e:  # a rule of the generator (init, the float type, the margin)
            raise ValueError(_in_file(str(e), args.config)) from e
        try:
            before = manifest.load(args.out)
        except manifest.StaleError:
            before = None
        if args.command == "generate":
            # all or nothing, under the folder's lock; what the previous generate wrote and
            # this one does not (another --prefix) goes in the same step
            written, removed = output.write(files, args.out)
            for path in written:
                print(f"wrote {path}")
            for path in removed:
                print(f"removed {path} (written by the previous generate only)")
            print(
                f"{args.out}: {len(written)} files from {args.config} (sha256 of the values the"
                f" C depends on {manifest.c_digest(cfg)[:16]}, prefix {prefix})"
            )
            return 0
        stale, extra = emit.differences(cfg, args.out, prefix)
        for n in stale:
            print(f"{args.out / n}: differs from what {args.config} generates", file=sys.stderr)
        for n in extra:
            print(f"{args.out / n}: not produced by the generator", file=sys.stderr)
        if stale or extra:
            held = before.config.get("name") if before else None
            if held and held != f"{cfg.name}.toml":
                print(f"{args.out} holds the C of {held}, not of {args.config}", file=sys.stderr)
            print(
                f"{args.out} is stale: {manifest.fix_command(args.out, args.config)}"
                " (and commit the result, if it is the repository's generated/)",
                file=sys.stderr,
            )
            return 1
        print(f"{args.out}: {len(files)} files match {args.config}")
        return 0
    except ValueError as e:  # ConfigError included: the message names field, value and rule
        print(f"error: {e}", file=sys.stderr)
        return 2


def _in_file(message: str, path: Path) -> str:
    """The message led by the config's path (once), as every config error is."""
    if message.startswith(f"{path}:"):
        return message
    stem = f"{path.stem}: "
    return f"{path}: {message[len(stem) :] if message.startswith(stem) else message}"


def _inspect(cfg: config.Config, args) -> int:
    law = backstepping.derive(cfg, args.barrier)
    if not args.names and args.out is None:
        print("expressions:", ", ".join(sorted(law.terms)))
        return 0
    for name in args.names:
        text = inspect.render(inspect.expression(law, name), args.format, not args.no_simplify)
        print(f"--- {name} ---\n{text}")
    if args.out is not None:
        try:
            args.out.mkdir(parents=True, exist_ok=True)
            terms = inspect.chain_terms(law) if isinstance(cfg, ChainConfig) else inspect.DOC_TERMS
            text = inspect.derivation_markdown(law, cfg.name, terms)
            (args.out / "derivation.md").write_text(text)
        except OSError as e:
            raise ValueError(f"--out {args.out}: cannot write derivation.md ({e.strerror})") from e
        print(f"wrote {args.out / 'derivation.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
