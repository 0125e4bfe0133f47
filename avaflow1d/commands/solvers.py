"""``avaflow1d solvers``: list the backends."""

from __future__ import annotations

NAME = "solvers"


def register(sub):
    s = sub.add_parser("solvers", help="list the solver backends",
                       description="List the registered solver backends and their options.")
    s.add_argument("-v", "--verbose", action="store_true", help="also list each backend's options")
    s.set_defaults(func=main)


def main(args):
    from ..solvers import solvers

    width = max(len(n) for n in solvers)
    for name, backend in solvers.items():
        print(f"{name:<{width}}  {backend.description}")
        if args.verbose:
            for key in backend.OPTIONS:
                choices = f" ({' | '.join(key.choices)})" if key.choices else ""
                print(f"{'':<{width}}    {key.name}{choices}: {key.doc}")
    return 0


