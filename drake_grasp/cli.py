"""The ``drake-grasp`` command line (also ``python -m drake_grasp``).

Exit codes: 0 success, 1 the task ran and failed (e.g. the object was dropped),
2 bad input (unknown object, unreadable mesh, bad scenario, unavailable models).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from drake_grasp.commands import COMMANDS
from drake_grasp.errors import DrakeGraspError, InvalidInputError, ModelUnavailableError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    parser = _Parser(prog="drake-grasp", description="A multifingered grasping pipeline in Drake.")
    parser.add_argument("--verbose", action="store_true", help="show Drake's log messages")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    modules = {}
    for name in COMMANDS:
        module = importlib.import_module(f"drake_grasp.commands.{name}")
        module.add_arguments(sub.add_parser(module.NAME, help=module.HELP, description=module.HELP))
        modules[module.NAME] = module
    return parser, modules


def main(argv: list[str] | None = None) -> int:
    parser, modules = build_parser()
    args = parser.parse_args(argv)
    if not args.verbose:
        import logging

        import pydrake.common  # noqa: F401  (installs the "drake" logger, synced with C++)

        logging.getLogger("drake").setLevel(logging.WARNING)
    try:
        return modules[args.command].run(args)
    except (InvalidInputError, ModelUnavailableError) as exc:
        print(f"drake-grasp {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except DrakeGraspError as exc:
        print(f"drake-grasp {args.command}: failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except BrokenPipeError:  # e.g. `drake-grasp objects | head`: not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
