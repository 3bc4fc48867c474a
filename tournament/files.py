"""Reading the user's files: regular files only, bounded in size and nesting, every fault a
clear error that names the file."""

from __future__ import annotations

import json
import os
import stat
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from tournament.errors import SpecError

MAX_FILE_BYTES = 16 << 20
"""Largest arena, tournament, state or record file the tool reads."""

MAX_DEPTH = 32
"""Deepest nesting of tables and lists accepted in a file."""


def _a(word: str) -> str:
    return ("an " if word[:1] in "aeiou" else "a ") + word


def read_text(path: Path | str, what: str, limit: int = MAX_FILE_BYTES) -> str:
    """A text file's contents, or a SpecError naming the file: missing, a folder, not a
    regular file (a FIFO or a device is never opened), too large, unreadable, not UTF-8."""
    path = Path(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise SpecError(f"{path}: no such {what} file") from None
    except OSError as exc:
        raise SpecError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise SpecError(f"{path}: is a directory, not {_a(what)} file")
    if not stat.S_ISREG(info.st_mode):
        raise SpecError(f"{path}: is not a regular file (a device, FIFO or socket); "
                        f"{_a(what)} file must be one")
    if info.st_size > limit:
        raise SpecError(f"{path}: is {info.st_size} bytes; {what} files may have at most "
                        f"{limit}")
    try:
        # O_NONBLOCK: had the file been swapped for a FIFO since, opening it does not hang.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise SpecError(f"{path}: is not a regular file; {_a(what)} file must be one")
            data = f.read(limit + 1)
    except OSError as exc:
        raise SpecError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise SpecError(f"{path}: has more than {limit} bytes; {what} files may have at most "
                        f"{limit}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(f"{path}: is not UTF-8 text (byte {exc.start})") from None


def check_depth(value: Any, where: str, limit: int = MAX_DEPTH) -> None:
    """Refuse tables and lists nested deeper than ``limit`` (checked without recursion)."""
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        children: Iterable[Any]
        if isinstance(item, dict):
            children = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        if depth > limit:
            raise SpecError(f"{where}: tables and lists are nested more than {limit} deep")
        stack.extend((child, depth + 1) for child in children)


def _parse(loads: Any, text: str, where: str, fmt: str) -> Any:
    try:
        data = loads(text)
    except ValueError as exc:  # TOMLDecodeError and JSONDecodeError are ValueErrors
        raise SpecError(f"{where}: is not valid {fmt}: {exc}") from None
    except RecursionError:
        raise SpecError(f"{where}: tables and lists are nested more than {MAX_DEPTH} deep"
                        ) from None
    check_depth(data, where)
    return data


def parse_toml(text: str, where: str) -> dict[str, Any]:
    """A TOML document, its nesting bounded."""
    return _parse(tomllib.loads, text, where, "TOML")


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def parse_json(text: str, where: str) -> Any:
    """A JSON document, its nesting bounded (non-standard NaN and Infinity refused)."""
    return _parse(lambda t: json.loads(t, parse_constant=_no_constant), text, where, "JSON")


def load_toml(path: Path | str, what: str) -> dict[str, Any]:
    """Read and parse a TOML file of the given kind."""
    return parse_toml(read_text(path, what), str(path))


def load_json(path: Path | str, what: str) -> Any:
    """Read and parse a JSON file of the given kind."""
    return parse_json(read_text(path, what), str(path))


SQLITE_HEADER = b"SQLite format 3\x00"
"""The first bytes of every SQLite database file."""


def output_file(path: Path | str, option: str, suffixes: tuple[str, ...] = ()) -> Path:
    """A file the user asked to have written, checked before any work: a SpecError naming
    ``option`` if its suffix is not one of ``suffixes`` (any, if empty), if it is a folder or
    not a regular file, or if it holds a SQLite database (an export or a figure never
    overwrites a results database)."""
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        allowed = " or ".join(filter(None, [", ".join(suffixes[:-1]), suffixes[-1]]))
        raise SpecError(f"{option} {path}: must end in {allowed}")
    try:
        info = os.stat(path)
    except FileNotFoundError:
        return path
    except OSError as exc:
        raise SpecError(f"{option} {path}: cannot be written: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise SpecError(f"{option} {path}: is a folder; name the file to write")
    if not stat.S_ISREG(info.st_mode):
        raise SpecError(f"{option} {path}: is not a regular file")
    try:
        with open(path, "rb") as f:
            database = f.read(len(SQLITE_HEADER)) == SQLITE_HEADER
    except OSError as exc:
        raise SpecError(f"{option} {path}: cannot be written: {exc.strerror or exc}") from None
    if database:
        raise SpecError(f"{option} {path}: holds a SQLite database; it is not overwritten "
                        "(name another file)")
    return path


def output_folder(path: Path | str, option: str) -> Path:
    """A folder the user asked to have a report written into: a SpecError naming ``option``
    if something other than a folder is there."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise SpecError(f"{option} {path}: is a file, not a folder")
    return path
