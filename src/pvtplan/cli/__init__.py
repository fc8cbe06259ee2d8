"""The ``pvtplan`` command line: the only package that prints or exits.

Exit codes: 0 success; 1 infeasible, search limit, violations found or
simulated risk above the bound; 2 bad input (unreadable or invalid file,
bad option); 3 an internal error; 128 + the signal's number when stopped by
Ctrl-C (130), SIGTERM (143) or SIGHUP (129). The rules every command keeps
are in :mod:`.base` (:func:`.base.handle_errors`). Commands stay thin: they read files, call
the library, and render results (:mod:`.render`). Each command imports the
library parts it needs when it runs, so ``pvtplan --version`` and ``--help``
stay fast.
"""

from __future__ import annotations

import logging
import sys

# the command modules register their commands on the apps, in --help order
from . import plan, simulate, figures, demo  # noqa: F401  (registration)
from . import scenario, bench  # noqa: F401  (registration)
from . import layouts  # noqa: F401  (registration: scenario warehouse, scenario movingai)
from . import execute  # noqa: F401  (registration: execute, replan, export)
from .base import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERNAL, EXIT_OK, app, bench_app, scenario_app

app.add_typer(scenario_app, name="scenario")
app.add_typer(bench_app, name="bench")

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILED", "EXIT_INTERNAL", "EXIT_OK", "app", "main"]


def main() -> None:
    """Console entry point (``pvtplan``, and ``python -m pvtplan``)."""
    # the library only logs; here its warnings become one plain line each
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("pvtplan: warning: %(message)s"))
    handler.setLevel(logging.WARNING)
    root = logging.getLogger("pvtplan")
    root.addHandler(handler)
    root.propagate = False
    app(prog_name="pvtplan")


if __name__ == "__main__":
    main()
