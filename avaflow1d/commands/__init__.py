"""Subcommands of the command line, one module each.

A command module defines ``register(subparsers)``, which adds its parser and sets
``func``; it imports anything heavy inside its functions so that
``avaflow1d --help`` stays fast.  Add a command by adding its module name here.
"""

COMMANDS = ("run", "solvers", "bench", "sweep", "diff", "rerun", "plot", "export")
