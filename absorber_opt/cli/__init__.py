"""The ``absorber-opt`` command line.

Each sub-command lives in its own module of this package and provides
``register(subparsers)``, which adds its parser and sets ``func=handler``; the handler
takes the parsed arguments and returns the exit code. Commands hold no physics: they
read input, call the library and print or write results. User mistakes
([`InputError`][], exit 2) and failed solves ([`SolveError`][], exit 1) end as one
line on stderr, never a traceback; so does anything else that escapes a command (an
``OSError`` such as a full device, or a bug: exit 1, the error's class named).
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import os
import pkgutil
import sys
from collections.abc import Sequence

from absorber_opt.errors import InputError, SolveError

__all__ = [
    "EXIT_INPUT",
    "EXIT_SOLVE",
    "OutputError",
    "build_parser",
    "main",
    "print_json",
    "run",
    "seed",
]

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


MAX_SEED = 2**63 - 1


def seed(text: str) -> int:
    """An argparse type: a random generator's seed, 0 to `MAX_SEED`."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be 0 to 2**63 - 1, got {text}")
    return value


class OutputError(RuntimeError):
    """A result that cannot be printed as asked (e.g. a non-finite number in JSON)."""


def print_json(obj: object) -> None:
    """Print one JSON object (the ``--json`` output of every command).

    The text is built before anything is printed, so a value JSON cannot hold (inf, nan)
    is refused without leaving half an object on stdout.
    """
    try:
        text = json.dumps(obj, indent=2, allow_nan=False)
    except ValueError as exc:
        raise OutputError(f"the result holds a non-finite number ({exc}); not printed") from None
    sys.stdout.write(text + "\n")


def _one_line(exc: object) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 400 else text[:400] + " ..."


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the flush at exit cannot fail again."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_INPUT
    name = f"absorber-opt {args.command}"
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a full device fails here, inside the handlers below
        return code
    except InputError as exc:
        print(f"{name}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INPUT
    except SolveError as exc:
        print(f"{name}: solve failed: {_one_line(exc)}", file=sys.stderr)
        return EXIT_SOLVE
    except OutputError as exc:
        print(f"{name}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_SOLVE
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # e.g. `absorber-opt modes --json | head`; silence the flush at exit too
        _silence_stdout()
        return 0
    except OSError as exc:  # stdout on a full device, a folder made read-only mid-run ...
        _silence_stdout()
        what = f"{exc.filename}: {exc.strerror}" if exc.filename else (exc.strerror or exc)
        print(f"{name}: system error: {_one_line(what)} ({type(exc).__name__})", file=sys.stderr)
        return EXIT_SOLVE
    except Exception as exc:  # last resort: a bug, but still one line, never a traceback
        print(
            f"{name}: internal error: {type(exc).__name__}: {_one_line(exc)} (please report it)",
            file=sys.stderr,
        )
        return EXIT_SOLVE


def run() -> None:
    """The ``absorber-opt`` process: [`main`][], then exit with its code.

    Every object left is frozen (``gc.freeze``) before the interpreter shuts down, so its
    final garbage collections skip the ~5e4 objects (numpy, scipy, CasADi ...) whose
    memory the OS frees anyway (0.05-0.1 s of ``design``'s ~0.7 s wall, measured for
    issue 21). atexit handlers still run; objects caught in reference cycles are not
    finalised at exit, which Python never promises (every file here is closed by then).
    Only the process's entry point does this: an in-process ``main()`` (tests) does not.
    """
    code = main()
    gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    run()
