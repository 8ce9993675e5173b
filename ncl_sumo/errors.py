"""The exception types that the CLI turns into a one-line message and an exit code."""


class UserError(Exception):
    """Bad input from the user: the message says what is wrong and how to fix it (exit code 2)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C (unfinished runs are removed), exit code 143."""
