"""The ``perftime`` command line.

Each sub-command lives in its own module with a ``register(subparsers)``
function that adds its parser and sets ``func`` to a callable taking the
parsed arguments and returning an exit code.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from perftime import __version__

#: modules that add sub-commands; a missing optional one is skipped
COMMAND_MODULES = (
    "perftime.cmd_retime",
    "perftime.cmd_demo",
    "perftime.cli_capture",
    "perftime.cmd_calibrate",
    "perftime.cmd_studio",
    "perftime.cmd_path",
    "perftime.cmd_evaluate",
)


class UserError(Exception):
    """A problem the user can fix; printed as one line, exit code 2."""


def _user_errors() -> tuple[type[BaseException], ...]:
    errs: list[type[BaseException]] = [UserError]
    for mod, name in (
        ("retime.errors", "RetimeError"),
        ("replay.errors", "ReplayError"),
        ("capture.errors", "CaptureError"),
    ):
        try:
            errs.append(getattr(importlib.import_module(mod), name))
        except (ImportError, AttributeError):
            pass
    return tuple(errs)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="perftime",
        description=(
            "Act out the timing of a keyframe animation with a mouse, pen tablet or "
            "webcam wand, and retime the keyframes to match without moving the path."
        ),
        epilog="Run 'perftime demo' to see it work on bundled data; 'perftime COMMAND --help' for each command.",
    )
    parser.add_argument("--version", action="version", version=f"perftime {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for modname in COMMAND_MODULES:
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:
                continue
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except _user_errors() as exc:
        print(f"perftime {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"perftime {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
