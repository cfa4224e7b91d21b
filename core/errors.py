"""The errors the product raises: each names what was wrong, and subclasses the builtin a
caller would already catch (``ValueError``, ``KeyError``)."""

from __future__ import annotations


class OrigamiError(Exception):
    """Base of every error Origami Studio raises on purpose."""


class InvalidInput(OrigamiError, ValueError):
    """An input value is out of range, of the wrong shape or inconsistent.

    Attributes:
        field: Where the bad value is, as a path into the input (``"targets[3].position"``,
            ``"initial_tendons"``, ``"path"``).
        message: What is wrong with it, without the field.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")

    def __reduce__(self) -> tuple[type[InvalidInput], tuple[str, str]]:
        # Rebuilt from both parts when it crosses a process boundary (job workers, Dask).
        return (type(self), (self.field, self.message))

    @property
    def root(self) -> str:
        """The top-level name of :attr:`field` (``"targets[3].position"`` -> ``"targets"``)."""
        return self.field.split(".", 1)[0].split("[", 1)[0].strip()


class SceneNotFound(OrigamiError, KeyError):
    """No scene file of that name.

    Attributes:
        name: The scene asked for.
    """

    def __init__(self, name: str, message: str) -> None:
        self.name = name
        super().__init__(message)

    def __reduce__(self) -> tuple[type[SceneNotFound], tuple[str, str]]:
        return (type(self), (self.name, str(self.args[0])))

    def __str__(self) -> str:
        return str(self.args[0])
