"""The one exception type for user mistakes; the CLI prints it as `padl: error: ...`."""

import sys
from typing import NoReturn


class PadlError(Exception):
    """A user-facing error: bad input, bad flag, unreadable file."""


def print_error(message: object) -> None:
    """The one-line `padl: error: ...` on stderr (the CLI's and the scripts' format)."""
    print(f"padl: error: {message}", file=sys.stderr)


def exit_with_error(exc: Exception) -> NoReturn:
    """For scripts (benchmarks): print `padl: error: ...` on stderr and exit with status 2, as the CLI does."""
    print_error(exc)
    raise SystemExit(2)
