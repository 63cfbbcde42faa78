"""Exceptions of the gonio module.

Bad input (a malformed material, a bad plan, a wrong-shaped array, a direction outside the
sampled range) raises the built-in ValueError with the message the CLI would print. The classes
here carry the status code of what failed as ``.code`` (its name, e.g. ``"NOT_FOUND"``) and the
message as ``.message``.
"""


class Error(Exception):
    """A gonio operation failed; ``code`` is the status code's name."""

    def __init__(self, code, message):
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


class NotFoundError(Error, LookupError):
    """Something named does not exist (a preset, a file)."""


class RpcError(Error):
    """A call to a coordinator failed; ``code`` is the gRPC status code's name."""
