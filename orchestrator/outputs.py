"""Output folders as transactions: a folder holds one complete run, or is left as it was.

A command builds its output in a staging folder beside the target and moves it into place only
when everything is written, so the target never mixes two runs and a failure or an interrupt
never costs the last complete result. A run that failed writes what it recorded to
``partial_path(target)`` beside the target, never over a complete result. ``check_target``
refuses, before any simulation, a target that cannot become a folder.
"""

from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from orchestrator.results import Result

PARTIAL_SUFFIX = ".partial"


class OutputError(ValueError):
    """A target that cannot hold the output; the message names it and says what to do."""


def check_target(target: str | Path, kind: str = "folder") -> Path:
    """``target`` as a path, refused at once if a ``kind`` (folder or file) cannot be written there."""
    target = Path(target)
    if kind == "folder" and target.exists() and not target.is_dir():
        raise OutputError(f"{target}: is a file, not a folder; give --out a folder (it is created or replaced whole)")
    if kind == "file" and target.is_dir():
        raise OutputError(f"{target}: is a folder; give a file name")
    parent = next((p for p in (target.parent, *target.parent.parents) if p.exists()), Path("."))
    if not parent.is_dir():
        raise OutputError(f"{target}: {parent} is a file, so {target} cannot be created")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{target}: cannot write in {parent} (permission denied); choose another place")
    return target


@contextmanager
def staged_folder(target: str | Path) -> Iterator[Path]:
    """Yield a new staging folder; on success it replaces ``target`` whole, on failure it goes."""
    target = check_target(target)
    staging = target.with_name(f".{target.name}.staging-{uuid.uuid4().hex[:8]}")
    staging.mkdir(parents=True)
    try:
        yield staging
    except OSError as error:  # a full or failing disk: the target stays as it was
        shutil.rmtree(staging, ignore_errors=True)
        raise OutputError(f"{target}: writing the output failed ({error.strerror or error}); {target} is "
                          "unchanged") from None
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    _replace(target, staging)


def partial_path(target: str | Path, kind: str = "folder") -> Path:
    """Where a failed run into ``target`` leaves what it recorded: ``<target>.partial/result.csv`` for
    a folder, ``<stem>.partial<suffix>`` beside a file."""
    target = Path(target)
    if kind == "file":
        return target.with_name(f"{target.stem}{PARTIAL_SUFFIX}{target.suffix}")
    return target.with_name(target.name + PARTIAL_SUFFIX) / "result.csv"


def write_partial(result: Result, target: str | Path, kind: str = "folder", quoted_header: bool = False) -> Path:
    """Write the incomplete ``result`` as CSV to ``partial_path(target, kind)``, replacing what was there."""
    path = partial_path(target, kind)
    if kind == "file":
        return result.write_csv(path, quoted_header=quoted_header)
    with staged_folder(path.parent) as staging:
        result.write_csv(staging / path.name, quoted_header=quoted_header)
    return path


def _replace(target: Path, staging: Path) -> None:
    """Move ``staging`` onto ``target``; of two runs finishing together, the later one wins whole."""
    for _ in range(10):
        old = target.with_name(f".{target.name}.old-{uuid.uuid4().hex[:8]}")
        try:
            target.rename(old)
        except FileNotFoundError:
            old = None
        try:
            staging.rename(target)
        except OSError:  # another run put its folder in between: try again
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
            continue
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return
    raise OutputError(f"{target}: could not move the finished output into place; it is in {staging}")
