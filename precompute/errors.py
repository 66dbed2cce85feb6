"""The one exception type a user sees: a one-line message naming the file and the fix."""

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad user input (a file, an argument). The CLI prints ``str(err)`` and exits 2."""
