"""The ``drake-grasp`` command line (also ``python -m drake_grasp``).

Exit codes: 0 success, 1 the task ran and failed (e.g. the object was dropped),
2 bad input (unknown object, unreadable mesh, bad scenario, an output path that cannot be
written, unavailable models), 130 interrupted (Ctrl-C). Every error is one line on
stderr, ``drake-grasp COMMAND: error: ...``; docs/cli.md lists them.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from drake_grasp import __version__
from drake_grasp.commands import COMMANDS
from drake_grasp.errors import DrakeGraspError, InvalidInputError, ModelUnavailableError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _add_verbose(p: argparse.ArgumentParser, default) -> None:
    p.add_argument("--verbose", action="store_true", default=default, help="show Drake's log messages")


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    parser = _Parser(prog="drake-grasp", description="A multifingered grasping pipeline in Drake.")
    parser.add_argument("--version", action="version", version=f"drake-grasp {__version__}")
    _add_verbose(parser, False)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    modules = {}
    for name in COMMANDS:
        module = importlib.import_module(f"drake_grasp.commands.{name}")
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        # also accepted after the subcommand; SUPPRESS keeps the top-level value otherwise
        _add_verbose(p, argparse.SUPPRESS)
        modules[module.NAME] = (module, p)
    return parser, modules


def _check_seed(args, parser) -> None:
    """Every command's ``--seed`` is a non-negative integer (numpy refuses negative seeds)."""
    seed = getattr(args, "seed", None)
    if isinstance(seed, int) and seed < 0:
        parser.error(f"argument --seed: must be an integer >= 0, got {seed}")


def _quiet_logs() -> None:
    import logging

    import pydrake.common  # noqa: F401  (installs the "drake" logger, synced with C++)

    logging.getLogger("drake").setLevel(logging.WARNING)


def _one_line_warnings(command: str) -> None:
    """Python warnings (a decomposition that misses its error bound, a repaired mesh) as one
    line each, without the source line that ``warnings`` prints by default."""
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"drake-grasp {command}: warning: {message}", file=sys.stderr)

    warnings.showwarning = show


def _run(argv) -> int:
    parser, modules = build_parser()
    args = parser.parse_args(argv)  # --help, --version and usage errors exit here (SystemExit 0 or 2)
    module, sub = modules[args.command]
    try:
        _check_seed(args, sub)
    except SystemExit as exc:  # after parsing: the code is returned, as for every later check
        return exc.code
    if not args.verbose:
        _quiet_logs()
    _one_line_warnings(args.command)
    try:
        return module.run(args)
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
    except OSError as exc:  # an output or input path the system refuses (permissions, a full disk, ...)
        where = f" {exc.filename}" if exc.filename else ""
        print(f"drake-grasp {args.command}: error: cannot use{where}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def main(argv: list[str] | None = None) -> int:
    """Runs one command; returns its exit code (Ctrl-C: one line on stderr and 130). A usage
    error, ``--help`` and ``--version`` raise argparse's SystemExit (2, 0, 0)."""
    try:
        return _run(argv)
    except KeyboardInterrupt:
        command = next((a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")), "")
        print(f"drake-grasp{' ' + command if command else ''}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    raise SystemExit(main())
