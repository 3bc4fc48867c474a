"""Digests of code and data that can play a match: a source tree's files, and the tool's own
code (``tool_code_digest``), read without importing any of it (``show`` checks them fast)."""

from __future__ import annotations

import fnmatch
import hashlib
import importlib.util
from collections.abc import Iterable
from functools import cache
from pathlib import Path

import tournament

SOLVER_DISTRIBUTIONS = ("numpy", "scipy", "ortools")
"""Libraries whose version can change a match (they compute the LP plans and distances)."""


NOT_PLAYING = ("cli", "output", "web", "arenas")
"""Folders of the tool that no match runs: the command line, the reports and the viewer
(above the layers that play, which import none of them: the import contracts), and the
built-in arenas, which count by their content (``arena_part``)."""

LARGEST_DIGESTED = 8 << 20
"""A package file larger than this (a model's weights) counts by its size and time of change,
not its content."""
MOST_DIGESTED = 64 << 20
"""Bytes of a package's files read for its digest in all; the files past it (in path order)
count by their size and time of change (a package of data shards costs no more)."""


UNCOUNTED_FOLDERS = frozenset({
    "__pycache__", ".git", ".hg", ".svn", ".venv", ".tox", ".nox", ".eggs", ".mypy_cache",
    ".pytest_cache", ".ruff_cache", ".ipynb_checkpoints", ".idea", ".vscode"})
"""Folders of a source tree its digest leaves out: compiled caches of its sources, version
control, environments and tools' caches (which change as the tools run, not as it does)."""


SCRATCH = (".*.sw?", "*~", ".#*", ".DS_Store")
"""Files editors and file managers leave beside the ones they open, which a digest leaves out
(opening a file changes no play)."""


def tree_digest(places: Iterable[Path], suffixes: tuple[str, ...] = ()) -> str:
    """The digest of files and folders: each file's path within its folder and content (its
    data files too, hidden ones and sourceless compiled modules among them: a table it reads
    is its code as much), in path order (``UNCOUNTED_FOLDERS`` and ``SCRATCH`` left out; an
    unreadable file counts by its path); ``suffixes``: those files only."""
    digest, read = hashlib.sha256(), 0
    for place in places:
        files = [place] if place.is_file() else sorted(
            f for f in place.rglob("*")
            if f.is_file() and not UNCOUNTED_FOLDERS.intersection(f.relative_to(place).parts)
            and not any(fnmatch.fnmatchcase(f.name, p) for p in SCRATCH)
            and (not suffixes or f.suffix in suffixes))
        for file in files:
            digest.update(f"{file.name if file == place else file.relative_to(place)}\0".encode())
            try:
                size = file.stat().st_size
                if size <= LARGEST_DIGESTED and read + size <= MOST_DIGESTED:
                    digest.update(file.read_bytes())
                    read += size
                else:
                    digest.update(f"{size} bytes, modified {file.stat().st_mtime_ns}".encode())
            except OSError as exc:
                digest.update(f"unreadable: {exc.strerror}".encode())
    return digest.hexdigest()[:16]


@cache
def tool_code_digest() -> str:
    """The digest of the tool's Python files that can play a match (``tree_digest``): its
    package but the folders ``NOT_PLAYING``, and the built-in strategies (installed inside
    it, or served from their own folder by an editable install: the same digest)."""
    root = Path(tournament.__file__).parent
    places = [p for p in root.iterdir()
              if p.name not in NOT_PLAYING and p.name != "__pycache__"
              and not p.name.startswith(".") and (p.is_dir() or p.suffix == ".py")]
    spec = importlib.util.find_spec("tournament.strategies")
    for folder in (spec.submodule_search_locations or []) if spec else []:
        if not Path(folder).resolve().is_relative_to(root.resolve()):
            places.append(Path(folder))
    parts = [f"{place.name}\0{tree_digest((place,), ('.py',))}"  # each by name
             for place in sorted(places, key=lambda p: p.name)]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:16]


def distribution_version(name: str) -> str | None:
    """The installed version of distribution ``name``, or None, read from the head of its
    metadata (``importlib.metadata.version`` parses all of it: milliseconds a package)."""
    # here, not at the top: --help stays fast
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        dist = distribution(name)
    except PackageNotFoundError:
        return None
    for line in (dist.read_text("METADATA") or dist.read_text("PKG-INFO") or "").splitlines():
        if line.startswith("Version:"):
            return line.removeprefix("Version:").strip()
        if not line:  # the headers end at the first blank line
            break
    return dist.version


@cache
def code_stamp() -> str:
    """The digest of what every match of the tool's own strategies on its own arenas rests
    on beyond its configuration: the tool's version and code, its arenas' files and the
    versions of the libraries that compute its plans. A run of those alone keeps it: while
    it is the same, none of the run's stored matches can be of other code than would play
    them now (``show`` need not load the strategies to tell)."""
    spec = importlib.util.find_spec("tournament.arenas")
    arenas = [Path(p) for p in (spec.submodule_search_locations or [])] if spec else []
    parts = [tournament.__version__, tool_code_digest(), tree_digest(arenas, (".toml",)),
             *(f"{dist} {distribution_version(dist)}" for dist in SOLVER_DISTRIBUTIONS)]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:16]
