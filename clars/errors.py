"""Errors a user can cause. The CLI prints their message as one line and exits with status 2."""


class ClarsError(ValueError):
    """A problem with the user's input (a file, a config value, a name), not a bug in clars.

    The message names the file (and line, where it applies) and what is wrong.
    """
