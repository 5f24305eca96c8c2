"""User-facing errors: one exception type whose message names the thing and the fix."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar

_F = TypeVar("_F", bound=Callable[..., Any])

_MALFORMED = (TypeError, ValueError, KeyError, AttributeError, IndexError, OverflowError)
"""What a parser raises when a document holds a value of a kind it never expected (a list
where a number goes, a mapping where a name goes)."""


class QPRLError(Exception):
    """A mistake in user input (a path, an id, a config, a file).

    The command line prints the message as one paragraph, without a traceback.
    """


def parses_user_document(what: str, example: str) -> Callable[[_F], _F]:
    """Decorate a parser of hand-written documents: a value of a kind its checks did not
    foresee still ends in a QPRLError naming the document and a shipped ``example``, never in
    a bare TypeError from deep inside (the fuzz tests hold every parser to this)."""

    def wrap(fn: _F) -> _F:
        @functools.wraps(fn)
        def inner(*args: Any, **kwargs: Any) -> Any:
            try:
                return fn(*args, **kwargs)
            except QPRLError:
                raise
            except _MALFORMED as err:
                raise QPRLError(
                    f"The {what} holds a value of a kind it cannot take ({type(err).__name__}: "
                    f"{err}). Compare each key with {example}, which shows every key with a "
                    "valid value."
                ) from err

        return inner  # type: ignore[return-value]

    return wrap
