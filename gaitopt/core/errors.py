"""Exceptions raised by gaitopt."""


class InputError(ValueError):
    """Bad user input: a one-line message naming the parameter and what is allowed."""
