"""The base of lovmm's user-facing errors, and the one way a command line reports them.

Every error that is bad input from the user (a config, a command line, a file, a name) derives
from :class:`LovmmError`, keeping its builtin base too (``class EvalError(LovmmError,
ValueError)``), so callers that catch ``ValueError`` still do. Exceptions that steer control flow
inside lovmm (a seed whose layout cannot be built, a policy with no move, a retry) are not user
errors and do not derive from it.

:func:`exit_on_user_error` runs a command's entry function: a user error becomes one line
``<prog>: error: <message>`` on stderr and exit status 2; ``LOVMM_DEBUG=1`` re-raises it instead,
so the traceback shows. Anything else propagates unchanged.

This module is in the bottom layer: it imports nothing from lovmm.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any

__all__ = ["USAGE_ERROR", "LovmmError", "debug", "exit_on_user_error", "one_line"]

USAGE_ERROR = 2  # the exit status of a user error (argparse's, for a bad command line)


class LovmmError(Exception):
    """A user-facing error whose message is one line naming what was wrong and what would be right."""


def debug() -> bool:
    """Whether ``LOVMM_DEBUG`` asks for tracebacks instead of one-line errors."""
    return bool(os.environ.get("LOVMM_DEBUG"))


def one_line(exc: BaseException) -> str:
    """The message of an exception as one line (whitespace runs joined; a KeyError's quotes dropped)."""
    text = " ".join(str(exc).split())
    if isinstance(exc, KeyError) and len(text) >= 2 and text[0] == text[-1] == "'":
        text = text[1:-1]
    return text or type(exc).__name__


def exit_on_user_error(
    fn: Callable[..., Any],
    argv: Any,
    prog: str,
    *,
    also: tuple[type[BaseException], ...] = (),
    also_if: Callable[[BaseException], bool] | None = None,
) -> int:
    """``fn(argv)`` as a command: its exit status, or 2 with one error line for a user error.

    A user error is a :class:`LovmmError`, an instance of one of ``also`` (builtins a command treats
    as bad input, e.g. ``FileNotFoundError``), or an exception for which ``also_if`` returns True.
    It is printed as ``<prog>: error: <message>`` on stderr (``prog`` is e.g. ``"lovmm eval"``);
    with ``LOVMM_DEBUG=1`` it is re-raised. The exit status is ``fn``'s return value when that is
    an int, else 0.
    """
    try:
        rc = fn(argv)
    except Exception as exc:
        user = isinstance(exc, (LovmmError, *also)) or (also_if is not None and also_if(exc))
        if not user or debug():
            raise
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
        return USAGE_ERROR
    return rc if isinstance(rc, int) and not isinstance(rc, bool) else 0
