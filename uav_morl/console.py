"""The rich console of the command line: the terminal's width, or a wide fixed width when piped to a log."""

import sys

from rich.console import Console


def make_console() -> Console:
    return Console(width=None if sys.stdout.isatty() else 150)
