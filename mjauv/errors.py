"""The one exception type for bad input: its message is a single line for the user."""


class MjauvError(Exception):
    """Bad input (vehicle name, coefficient, option): one line naming what and what was expected."""
