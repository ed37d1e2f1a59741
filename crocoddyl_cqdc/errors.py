"""The error a command reports as one line: a bad name or value given by its user.

A leaf module (it imports nothing from the package), so the experiments and
the command line share one exception class without an import cycle.
"""

EXIT_USAGE = 2
"""Exit status of a usage error (argparse's)."""


class UsageError(Exception):
    """A bad name or value on the command line: one line on stderr, exit status 2."""
