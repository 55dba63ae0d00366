"""The one exception type for bad input: the CLIs turn it into ``error: ...`` and exit code 2."""


class InputError(ValueError):
    """Bad input or usage. The message names what is wrong, where, and expected vs got, on one line."""
