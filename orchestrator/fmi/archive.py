"""Checks of an FMU (or SSP) archive before anything in it is extracted or loaded."""

from __future__ import annotations

import shutil
import stat
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

MAX_MEMBERS = 10_000
MAX_TOTAL_BYTES = 2 * 1024**3  # uncompressed
MAX_RATIO = 200  # uncompressed / compressed, per member (zip bombs)


class FmuArchiveError(ValueError):
    """The FMU file is not a safe, well-formed FMU archive."""


def check_archive(path: Path, required: str = "modelDescription.xml") -> None:
    """Refuse archives with absolute paths, '..', links, absurd sizes, or without the ``required`` member."""
    what = "SSP" if required.endswith(".ssd") else "FMU"
    if not path.is_file():
        raise FmuArchiveError(f"{path}: {what} file not found")
    try:
        archive = zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        raise FmuArchiveError(f"{path}: not an {what} (not a zip archive)") from None
    with archive:
        members = archive.infolist()
        if len(members) > MAX_MEMBERS:
            raise FmuArchiveError(f"{path}: {len(members)} archive members, more than {MAX_MEMBERS}")
        total = 0
        for member in members:
            name = PurePosixPath(member.filename.replace("\\", "/"))
            if name.is_absolute() or member.filename.startswith(("/", "\\")) or ":" in name.parts[0]:
                raise FmuArchiveError(f"{path}: member '{member.filename}' has an absolute path")
            if ".." in name.parts:
                raise FmuArchiveError(f"{path}: member '{member.filename}' points outside the archive ('..')")
            if stat.S_ISLNK(member.external_attr >> 16):
                raise FmuArchiveError(f"{path}: member '{member.filename}' is a symbolic link")
            total += member.file_size
            if member.compress_size and member.file_size / member.compress_size > MAX_RATIO:
                raise FmuArchiveError(f"{path}: member '{member.filename}' is compressed suspiciously well")
        if total > MAX_TOTAL_BYTES:
            raise FmuArchiveError(f"{path}: unpacks to {total} bytes, more than {MAX_TOTAL_BYTES}")
        if required not in archive.namelist():
            raise FmuArchiveError(f"{path}: no {required} at the top of the archive")


def extract(path: Path, required: str = "modelDescription.xml") -> Path:
    """Check and extract the archive into a new temporary folder; return the folder."""
    check_archive(path, required)
    folder = Path(tempfile.mkdtemp(prefix=f"driveline-{path.stem}-"))
    try:
        with zipfile.ZipFile(path) as archive:
            archive.extractall(folder)
    except Exception:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    return folder
