"""The exceptions Whorl raises: every one is a :class:`WhorlError`.

- :class:`ArgumentError` (also a ``ValueError``): a number, option or node that Whorl
  refuses, with the reason.
- :class:`SceneError` (also a ``ValueError``): a ``.ron`` scene file that is not a valid
  scene, with the line and column.
- :class:`BuildError` (also a ``RuntimeError``): a build that cannot be done as asked (an
  empty surface, or a build that must go in tiles into a file).
- :class:`WhorlOSError` (also an ``OSError``): a file that cannot be read or written.
- :class:`VdbFormatError` (a :class:`WhorlOSError`): a ``.vdb`` file that is malformed or holds
  no usable level set, with the byte ``offset`` where the reader stopped when there is one.

Wrong types (a string where a number belongs) raise Python's own ``TypeError``.
"""

from __future__ import annotations


class WhorlError(Exception):
    """The base of every error Whorl raises."""


class ArgumentError(WhorlError, ValueError):
    """A value Whorl refuses (out of range, not finite, an invalid node or option)."""


class SceneError(WhorlError, ValueError):
    """A scene file that is not a valid scene.

    ``path`` is the file, ``line`` and ``column`` (1-based) where the error stands, or 0 when
    it is not tied to a place in the file.
    """

    def __init__(self, message: str, path: str | None = None, line: int = 0, column: int = 0):
        super().__init__(message)
        self.path = path
        self.line = line
        self.column = column


class BuildError(WhorlError, RuntimeError):
    """A build that cannot be done as asked."""


class WhorlOSError(WhorlError, OSError):
    """A file that cannot be read or written (``errno``, ``strerror`` and ``filename`` as for
    ``OSError`` when the system gave an error number)."""


class VdbFormatError(WhorlOSError):
    """A ``.vdb`` file that is malformed or holds no usable level set.

    ``filename`` is the file, ``offset`` the byte where the reader found the problem (``None``
    when the problem is not at one place, e.g. a file with no level-set grid) and ``grid``
    the grid being read, if any.
    """

    def __init__(
        self,
        message: str,
        filename: str | None = None,
        offset: int | None = None,
        grid: str | None = None,
    ):
        super().__init__(message)
        self.filename = filename
        self.offset = offset
        self.grid = grid

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""
