"""One exception type for every user-facing failure.

The command line catches :class:`MocapError` and prints its message as one line on stderr
with a non-zero exit status; nothing else should reach the user as a traceback.
"""


class MocapError(Exception):
    """A failure caused by the input (bad file, wrong format, nobody in view...)."""


class Interrupted(MocapError):
    """The user stopped a run (Ctrl-C) after part of its work was kept."""
