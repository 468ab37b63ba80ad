"""Suggestions for a name that is not known: the 'did you mean' of every error message."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def did_you_mean(name: str, candidates: Iterable[str], what: str | None = None) -> str:
    """`` (did you mean 'x'?)`` for the close matches of ``name``.

    Without close matches: the list of the ``what`` there are, if ``what`` is given (for short
    lists, such as a system's components), else nothing (for long ones, such as an FMU's variables).
    """
    candidates = list(candidates)
    close = difflib.get_close_matches(name, candidates, n=3)
    if close:
        return " (did you mean " + " or ".join(repr(c) for c in close) + "?)"
    if what is None:
        return ""
    if candidates:
        return f" ({what}: {', '.join(candidates)})"
    return f" (there are no {what})"
