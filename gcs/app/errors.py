"""The error a person can fix: bad input (a missing or unreadable file, a wrong option value).

Its own module so that everything in ``gcs.app`` can raise it without importing anything heavier
(``gcs.cli`` turns it into exit code 2).
"""


class InputError(ValueError):
    """Bad input the user can fix: a missing or unreadable file, a wrong option value."""
