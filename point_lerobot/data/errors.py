"""One exception type for problems a user can fix (bad input, a root that exists, a damaged log).

The command-line programs print it as a single `error: ...` line instead of a traceback.
"""


class DataError(Exception):
    """A user-facing problem with the data or the arguments; the message names the field and the value."""
