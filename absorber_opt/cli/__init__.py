"""The ``absorber-opt`` command line.

Each sub-command lives in its own module of this package and provides
``register(subparsers)``, which adds its parser and sets ``func=handler``; the handler
takes the parsed arguments and returns the exit code. Commands hold no physics: they
read input, call the library and print or write results. User mistakes
(:class:`InputError`) and failed solves (:class:`SolveError`) end as one line on stderr
and a non-zero exit, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import pkgutil
import sys
from collections.abc import Sequence

from absorber_opt.errors import InputError, SolveError

EXIT_INPUT = 2
EXIT_SOLVE = 1


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, like every other error
        self.exit(EXIT_INPUT, f"absorber-opt: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="absorber-opt",
        description="Design dynamic vibration absorbers on vibrating structures "
        "(SI units; frequencies in Hz).",
    )
    from absorber_opt import __version__

    parser.add_argument("--version", action="version", version=f"absorber-opt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "register"):
            module.register(sub)
    return parser


def print_json(obj: object) -> None:
    """Print one JSON object (the ``--json`` output of every command)."""
    json.dump(obj, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_INPUT
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"absorber-opt {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except SolveError as exc:
        print(f"absorber-opt {args.command}: solve failed: {exc}", file=sys.stderr)
        return EXIT_SOLVE
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # e.g. `absorber-opt modes --json | head`; silence the flush at exit too
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
