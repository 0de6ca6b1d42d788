"""The one exception of user-defined models."""

from __future__ import annotations


class UserModelError(ValueError):
    """A problem in a user-defined model; ``field`` is the dotted config path."""

    def __init__(self, field: str, message: str):
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")
