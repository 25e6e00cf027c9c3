"""The one exception type for user mistakes; the CLI prints it as `padl: error: ...`."""


class PadlError(Exception):
    """A user-facing error: bad input, bad flag, unreadable file."""
