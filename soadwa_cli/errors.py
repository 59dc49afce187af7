"""The exception types for bad user input and for interrupted runs.

The CLI turns :class:`InputError` into one line on stderr and exit status 2, and
:class:`Interrupted` into one line and exit status 130 (SIGINT) or 143 (SIGTERM); library users
can catch both.
"""

from __future__ import annotations

import signal


class InputError(Exception):
    """Bad input: the message names the file, the key or the cell."""

    def __init__(self, message: str, *, source: str | None = None):
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)


class Interrupted(BaseException):
    """A run stopped by a signal (SIGINT or SIGTERM); its finished trials are kept in a checkpoint.

    A BaseException, like KeyboardInterrupt, so that no ``except Exception`` swallows it.
    ``done`` and ``total`` count trials; ``checkpoint`` is the staging folder that keeps them.
    """

    def __init__(self, signum: int = signal.SIGINT, done: int | None = None, total: int | None = None,
                 checkpoint: str | None = None):
        self.signum = int(signum)
        self.done = done
        self.total = total
        self.checkpoint = checkpoint
        super().__init__(signum, done, total, checkpoint)

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def short(value, limit: int = 40) -> str:
    """``repr(value)`` cut to at most `limit` characters, for error messages about bad values."""
    try:
        text = repr(value) if not isinstance(value, (list, dict, tuple)) else _short_container(value, limit)
    except Exception:  # a value whose repr fails still gets a message
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _short_container(value, limit: int) -> str:
    """The start of a container's repr, without building the whole (possibly enormous) string."""
    out, size = [], 0
    for piece in _iter_repr(value):
        out.append(piece)
        size += len(piece)
        if size > limit:
            break
    return "".join(out)


def _iter_repr(value, depth: int = 0):
    if depth > 20:
        yield "..."
        return
    if isinstance(value, dict):
        yield "{"
        for i, (k, v) in enumerate(value.items()):
            if i:
                yield ", "
            yield repr(k)[:50]
            yield ": "
            yield from _iter_repr(v, depth + 1)
        yield "}"
    elif isinstance(value, (list, tuple)):
        yield "[" if isinstance(value, list) else "("
        for i, v in enumerate(value):
            if i:
                yield ", "
            yield from _iter_repr(v, depth + 1)
        yield "]" if isinstance(value, list) else ")"
    else:
        yield repr(value)[:50]
