"""The ``avaflow1d`` command line.

Only argparse and the command modules (which import lazily) are loaded up front,
so ``avaflow1d --help`` stays fast.  Bad input prints one line and exits with 2; a
run that blows up writes what it computed and exits with 3.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import sys

from .errors import EXIT_BAD_INPUT, EXIT_FAILED_RUN, SceneError

__all__ = ["main", "program", "EXIT_BAD_INPUT", "EXIT_FAILED_RUN"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"avaflow1d: error: {message}\n")


def _parser(argv=None):
    """The argument parser; given `argv` naming a command, with that command only.

    Registering every command costs ~10-15 ms of a short run's start-up (their
    modules and some fifty arguments), and a command's parsing and help do not
    depend on its siblings.  Anything else (no command, an option, a typo) gets
    every command, for the top-level help and error messages.
    """
    from ._version import __version__
    from .commands import COMMANDS

    p = _Parser(prog="avaflow1d", description="One-dimensional Savage-Hutter avalanche simulations.")
    p.add_argument("--version", action="version", version=f"avaflow1d {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    names = [argv[0]] if argv and argv[0] in COMMANDS else COMMANDS
    for name in names:
        importlib.import_module(f".commands.{name}", __package__).register(sub)
    return p


def main(argv=None):
    """Entry point; returns the exit status."""
    if argv is None:
        argv = sys.argv[1:]
    parser = _parser(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return args.func(args) or 0
    except SceneError as exc:
        print(f"avaflow1d: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


#: Garbage-collector thresholds of the program (the default is (700, 10, 10)).
GC_THRESHOLDS = (50_000, 20, 10)


def program():
    """The ``avaflow1d`` program: `main` on ``sys.argv``; returns the exit status.

    Two settings of the garbage collector, for a process whose objects are
    nearly all modules and registries that live as long as it does:

    - It collects every 50 000 allocations rather than every 700: with the
      default thresholds the imports of a run (numpy, xarray, pandas, numba and
      its typing registries) have the collector walk the growing heap hundreds
      of times, a tenth to a fifth of a second of a warm run.  Garbage is still
      collected, just in larger batches.
    - The process ends right after `main`: a run's work is done and its files
      are written and closed.  `gc.freeze` then takes the objects out of the
      reach of the collections the interpreter makes at exit, which would walk
      every one of them (0.2 to 0.4 s) to free memory the operating system
      reclaims anyway.  Shutdown is otherwise the normal one: atexit handlers
      run, streams are flushed and closed.
    """
    gc.set_threshold(*GC_THRESHOLDS)
    status = main()
    gc.freeze()
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(program())
