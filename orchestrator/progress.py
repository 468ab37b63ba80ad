"""Progress for people at a terminal: bars of long runs, and a line per stage of long commands.

``enabled`` is ``None`` (show progress when stderr is a terminal) unless the command line's
``--quiet`` sets it to ``False``; a notebook's stderr is no terminal, so it stays quiet there.
"""

from __future__ import annotations

import sys

#: ``None``: when stderr is a terminal; ``False``: never (``--quiet``); ``True``: always
enabled: bool | None = None


def shown() -> bool:
    """Whether progress goes to stderr now."""
    return sys.stderr.isatty() if enabled is None else enabled


def stage(text: str) -> None:
    """One line saying what a long command does next (stderr, when progress is shown)."""
    if shown():
        print(f"  {text}", file=sys.stderr, flush=True)
