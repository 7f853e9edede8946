"""Exceptions shared by the package.

A :class:`UserError` is a mistake in what the user asked for (a bad config key, a missing file,
an impossible packing).  The ``sinternet`` command prints it as one line and exits non-zero,
without a traceback.  Anything else escaping is a bug.
"""


class UserError(Exception):
    """A user mistake, reported as a one-line message by the command line."""
