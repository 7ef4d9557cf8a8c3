"""Errors a user can cause. The CLI prints their message as one line and exits non-zero."""


class UserError(Exception):
    """Bad input or environment; the message says what was wrong and what to do about it."""
