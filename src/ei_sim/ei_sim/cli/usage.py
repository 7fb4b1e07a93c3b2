"""What every subcommand module shares with :mod:`ei_sim.cli.main`: the parser that raises
instead of printing, and the one-line failure.

Here, and not in :mod:`ei_sim.cli.main`, so that a subcommand never imports the module
that names it (``main``'s table imports the subcommands by name); and not in
:mod:`ei_sim.cli.common`, whose trial flags load the config (a few tenths of a second
``ei-forage --help`` and ``ei-forage game`` do not need).  Below the command line errors
are exceptions; a subcommand's ``run`` turns them into :func:`fail`.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["EXIT_BAD_INPUT", "Parser", "UsageError", "fail"]

EXIT_BAD_INPUT = 2


class UsageError(Exception):
    """Raised by the parsers instead of argparse's print-usage-and-exit."""


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (raised, handled in main)
        raise UsageError(f"{self.prog}: {message}")


def fail(message: str) -> int:
    """Print the one-line error and return the bad-input status."""
    print(f"ei-forage: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT
