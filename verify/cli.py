"""What every entry point of verify shares: reading the scenario and the generated/ that holds
its C, or one line on stderr and exit status 2.

Exit statuses, for every ``python -m verify...`` command: 0 every check passed, 1 a check
failed, 2 bad input or usage (a config error, a generated/ from another config, a missing
tool), with one message and no traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from codegen import emit, scenario
from codegen.config import Config
from codegen.manifest import Manifest, default_folder

USAGE = 2


def fail(message: str) -> SystemExit:
    """Print ``error: message`` to stderr; the SystemExit(2) to raise."""
    print(f"error: {message}", file=sys.stderr)
    return SystemExit(USAGE)


def load(config: str | Path, generated: str | Path) -> tuple[Config, Manifest]:
    """The scenario at ``config`` and the manifest of ``generated``, if generated/ holds the C
    of that scenario; else exit 2 naming both and the command that fixes it."""
    try:
        cfg = scenario.load(config)
        return cfg, emit.require_current(generated, cfg, config)
    except ValueError as e:  # ConfigError and StaleError: the message says what and how
        raise fail(str(e)) from None


def load_config(config: str | Path) -> Config:
    """The scenario at ``config`` (for commands that do not read generated/); exit 2 if bad."""
    try:
        return scenario.load(config)
    except ValueError as e:
        raise fail(str(e)) from None


class Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """``--help`` that names every option's default and keeps the docstring's line breaks;
    an option whose help already says its default (or whose default None means "derived",
    as its help explains) gets no second "(default: ...)"."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default is None or "default" in text:
            return text
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """Fills ``--generated`` from ``--config`` when not given (codegen.manifest.default_folder)."""

    def parse_known_args(self, args=None, namespace=None):
        ns, rest = super().parse_known_args(args, namespace)
        if getattr(ns, "generated", "") is None:
            ns.generated = default_folder(ns.config)
        return ns, rest


def parser(prog: str, description: str | None) -> argparse.ArgumentParser:
    """The argument parser of a ``python -m verify...`` command (see ``Formatter``)."""
    return _Parser(prog=prog, description=description, formatter_class=Formatter)


def scenario_options(ap: argparse.ArgumentParser) -> None:
    """--config and --generated, the two options of every command that reads generated/."""
    ap.add_argument("--config", type=Path, default=Path("configs/paper.toml"), help="scenario")
    ap.add_argument(
        "--generated",
        type=Path,
        default=None,
        help="the C of the scenario (default: generated/ for configs/paper.toml, else"
        " generated/<config name>/)",
    )


def _number(kind, ok, rule: str):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: must be {rule}") from None
        if not (math.isfinite(v) and ok(v)):
            raise argparse.ArgumentTypeError(f"{text!r}: must be {rule}")
        return v

    parse.__name__ = kind.__name__  # argparse names the type in its messages
    return parse


# argparse types: a bad value exits 2 with argparse's usage line and one error line
count = _number(int, lambda v: v >= 1, "an integer >= 1")
positive = _number(float, lambda v: v > 0, "a number > 0")
nonnegative = _number(float, lambda v: v >= 0, "a number >= 0")


def output_folders(*folders: Path) -> None:
    """Create each output folder (``--out``, ``--data``, ``--work``) before any run; exit 2 if
    one cannot be created or written to."""
    for folder in folders:
        try:
            Path(folder).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise fail(f"output folder {str(folder)!r}: cannot create it ({e.strerror})") from None
        if not os.access(folder, os.W_OK):
            raise fail(f"output folder {str(folder)!r}: not writable")
