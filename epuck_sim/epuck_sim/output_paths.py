"""Checking a command's output paths before any work, with a message that names the option.

Every command line tool takes an ``--out`` (a run directory, a results file, a bag directory);
a path under a file, or one that cannot be created (``/proc/...``, no permission), must fail at
once with one line naming the option and the problem, not with a bare ``[Errno 2]`` at the
end of an hour's work.
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["OutputPathError", "check_output_dir", "check_output_file"]


class OutputPathError(ValueError):
    """An output path that cannot be used; the message names the option and the reason."""


def _no_file_among(path: Path, flag: str, dirs: list[Path]) -> None:
    for parent in dirs:
        if parent.exists() and not parent.is_dir():
            where = f"{flag} {path}" if parent == path else f"{flag} {path}: {parent}"
            raise OutputPathError(f"{where} is a file, not a directory")


def _make_dir(path: Path, flag: str, directory: Path) -> None:
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        where = f"{flag} {path}" if directory == path else f"{flag} {path}: {directory}"
        raise OutputPathError(f"{where}: cannot create the directory ({exc.strerror or exc})") from None


def check_output_dir(path: Path, flag: str = "--out", create: bool = True) -> None:
    """`path` must be a directory or creatable as one; created now unless create=False (a
    directory another writer makes, e.g. a bag: then only its parents are checked)."""
    path = Path(path)
    _no_file_among(path, flag, ([path] if create else []) + list(path.parents))
    if create:
        _make_dir(path, flag, path)


def check_output_file(path: Path, flag: str = "--out") -> None:
    """`path` must be a file path whose folder exists or can be created (created now)."""
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(f"{flag} {path}: is a directory, expected a file path")
    _no_file_among(path, flag, list(path.parents))
    _make_dir(path, flag, path.parent)
