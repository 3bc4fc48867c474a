"""Control groups for the sandbox: one per child, so that its memory and its number of
processes are limited for the child and everything it starts together, not per process.

The tool makes a group of its own per template (cgroup v1's ``memory`` and ``pids``
hierarchies, or a cgroup v2 group with both controllers), where it may (as root, with
``/sys/fs/cgroup`` writable); the template makes one group below it per child.
"""

from __future__ import annotations

import os
from contextlib import suppress
from pathlib import Path

ROOT = Path("/sys/fs/cgroup")
PREFIX = "roboflag-"


def _v2() -> bool:
    return (ROOT / "cgroup.controllers").exists() and not (ROOT / "memory").is_dir()


def available() -> bool:
    """Whether this process may make the sandbox's groups."""
    if os.geteuid() != 0:
        return False
    if _v2():
        text = (ROOT / "cgroup.controllers").read_text() if os.access(ROOT, os.W_OK) else ""
        return {"memory", "pids"} <= set(text.split())
    return all(os.access(ROOT / kind, os.W_OK) for kind in ("memory", "pids"))


def make(tag: str) -> dict[str, str] | None:
    """A group per controller for one template (``{"memory": path, "pids": path}``, one and
    the same path on cgroup v2), or None where the machine does not allow it. Groups left
    by processes that are gone are removed first."""
    if not available():
        return None
    bases = {"memory": ROOT, "pids": ROOT} if _v2() else {k: ROOT / k for k in ("memory", "pids")}
    for base in set(bases.values()):
        # Other processes sweep at the same time: a group may vanish under the walk.
        with suppress(OSError):
            for stale in list(base.glob(f"{PREFIX}*")):
                owner = stale.name.removeprefix(PREFIX).split("-")[0]
                if owner.isdigit() and not Path(f"/proc/{owner}").exists():
                    remove(str(stale))
    out: dict[str, str] = {}
    try:
        for kind, base in bases.items():
            path = base / f"{PREFIX}{os.getpid()}-{tag}"
            path.mkdir(exist_ok=True)
            out[kind] = str(path)
        if _v2():
            (Path(out["memory"]) / "cgroup.subtree_control").write_text("+memory +pids")
    except OSError:
        for made in out.values():
            remove(made)
        return None
    return out


def remove(path: str) -> None:
    """Remove a group and the groups below it (each must hold no process any more)."""
    top = Path(path)
    try:
        below = sorted((p for p in top.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts))
    except OSError:  # gone already, or going: removed by another process
        below = []
    for group in [*below, top]:
        with suppress(OSError):
            group.rmdir()


def enter(groups: dict[str, str], name: str, pid: int) -> list[str]:
    """Make the groups ``name`` below ``groups`` and put process ``pid`` in them (it and what
    it starts then count together); the paths made."""
    made = []
    for path in dict.fromkeys(groups.values()):
        child = Path(path) / name
        with suppress(OSError):
            child.mkdir(exist_ok=True)
            (child / "cgroup.procs").write_text(str(pid))
            made.append(str(child))
    return made


def limit(paths: list[str], memory_bytes: int | None, processes: int) -> None:
    """Limit the groups ``paths`` (one child's) to ``memory_bytes`` of memory in all (swap
    included where the machine counts it) and ``processes`` processes."""
    for path in paths:
        group = Path(path)
        files = {"pids.max": str(processes)}
        if memory_bytes:
            files.update({"memory.limit_in_bytes": str(memory_bytes),
                          "memory.memsw.limit_in_bytes": str(memory_bytes),
                          "memory.max": str(memory_bytes), "memory.swap.max": "0"})
        for name, value in files.items():
            if (group / name).exists():
                with suppress(OSError):
                    (group / name).write_text(value)
