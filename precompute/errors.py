"""The one exception type a user sees: a one-line message naming the file and the fix.

The library raises ``InputError`` for every bad input (a file, an array, a parameter) at
its boundary and never prints; its messages name the file or the parameter, never a
command-line option. Only the command lines turn one into an ``error: ...`` line and an
exit code: for an error about a parameter (``param``) they name their own option for it
(``precompute.cli.error_line``).
"""

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad user input: ``str(err)`` is the one-line message.

    Parameters
    ----------
    message : str
        The problem and the fix; it starts with the file's name when a file is at fault.
    param : str, optional
        The library parameter at fault (e.g. ``"sparse"``); the message then starts with
        ``param=value:``.
    value : optional
        The value ``param`` was given.
    """

    def __init__(self, message, *, param=None, value=None):
        self.problem, self.param, self.value = message, param, value
        if param is None:
            super().__init__(message)
        elif value is None:  # the parameter is missing, not wrong
            super().__init__(f"{param}: {message}")
        else:
            super().__init__(f"{param}={value!r}: {message}")
