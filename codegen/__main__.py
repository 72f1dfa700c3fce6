"""Command line: ``python -m codegen generate|check [--config FILE] [--out DIR]``."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from codegen import config, emit

DEFAULT_CONFIG = Path("configs/paper.toml")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    for name, text in (
        ("generate", "write the C files"),
        ("check", "regenerate into a temporary folder; fail on any difference"),
    ):
        p = sub.add_parser(name, help=text)
        p.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="scenario TOML")
        p.add_argument("--out", type=Path, default=Path("generated"), help="output folder")
    args = ap.parse_args(argv)
    try:
        cfg = config.load(args.config)
        files = emit.render(cfg)
        if args.command == "generate":
            for path in emit.write(files, args.out):
                print(f"wrote {path}")
            return 0
        with tempfile.TemporaryDirectory() as tmp:
            emit.write(files, Path(tmp))
            stale = [
                n
                for n in files
                if not (args.out / n).is_file()
                or (args.out / n).read_bytes() != (Path(tmp) / n).read_bytes()
            ]
            extra = sorted(
                p.name for p in args.out.glob("*") if p.is_file() and p.name not in files
            )
        for n in stale:
            print(f"{args.out / n}: differs from what {args.config} generates", file=sys.stderr)
        for n in extra:
            print(f"{args.out / n}: not produced by the generator", file=sys.stderr)
        if stale or extra:
            print("generated/ is stale: run `make generate` and commit the result", file=sys.stderr)
            return 1
        print(f"{args.out}: {len(files)} files match {args.config}")
        return 0
    except ValueError as e:  # ConfigError included: the message names field, value and rule
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
