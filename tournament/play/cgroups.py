"""Control groups for the sandbox: one per child, so that its memory, its number of
processes and its share of the CPUs are limited for the child and everything it starts
together, not per process.

The tool makes a group of its own per template (cgroup v1's ``memory``, ``pids`` and, where
mounted, ``cpu`` hierarchies, or a cgroup v2 group with those controllers), where it may (as
root, with ``/sys/fs/cgroup`` writable): below the tool's own group of each hierarchy where it
may write there, at the hierarchy's root otherwise. The template makes one group below it per
child.
"""

from __future__ import annotations

import os
from contextlib import suppress
from pathlib import Path

ROOT = Path("/sys/fs/cgroup")
PREFIX = "roboflag-"
REQUIRED = ("memory", "pids")
"""Controllers the sandbox's groups need."""
OPTIONAL = ("cpu",)
"""Controllers the sandbox's groups use where the machine has them (and, on cgroup v1, the
``freezer`` hierarchy: ``freezer_available``)."""
PERIOD_US = 100_000
"""The period (microseconds) of a child's CPU quota."""


def _v2() -> bool:
    return (ROOT / "cgroup.controllers").exists() and not (ROOT / "memory").is_dir()


def _hierarchy(kind: str) -> Path:
    return ROOT if _v2() else ROOT / kind


def _own_paths() -> dict[str, str]:
    """This process's group per v1 controller, and its v2 group under ``""``."""
    out: dict[str, str] = {}
    with suppress(OSError):
        for line in Path("/proc/self/cgroup").read_text().splitlines():
            _, names, path = line.split(":", 2)
            for name in names.split(",") if names else [""]:
                out[name] = path
    return out


def own_group(kind: str) -> Path:
    """The group of controller ``kind`` this process is in (its hierarchy's root when that
    cannot be told)."""
    base = _hierarchy(kind)
    own = base / _own_paths().get("" if _v2() else kind, "/").lstrip("/")
    return own if own.is_dir() else base


def _subtree(path: Path) -> set[str]:
    """The controllers the groups below ``path`` get (cgroup v2)."""
    try:
        return set((path / "cgroup.subtree_control").read_text().split())
    except OSError:
        return set()


def _base(kind: str) -> Path:
    """Where the tool's groups of controller ``kind`` go: below the tool's own group where
    it may write there (on cgroup v2: where that group hands the controllers down), at the
    hierarchy's root otherwise."""
    own, root = own_group(kind), _hierarchy(kind)
    if own != root and os.access(own, os.W_OK) and (not _v2() or set(REQUIRED) <= _subtree(own)):
        return own
    return root


def available() -> bool:
    """Whether this process may make the sandbox's groups."""
    if os.geteuid() != 0:
        return False
    if _v2():  # a group made below the base gets the controllers the base hands down
        base = _base("memory")
        return os.access(base, os.W_OK) and set(REQUIRED) <= _subtree(base)
    return all(os.access(_base(kind), os.W_OK) for kind in REQUIRED)


def cpu_available() -> bool:
    """Whether the sandbox's groups can hold a child to a share of the CPUs."""
    if not available():
        return False
    if _v2():
        return "cpu" in _subtree(_base("cpu"))
    return (ROOT / "cpu").is_dir() and os.access(_base("cpu"), os.W_OK)


def freezer_available() -> bool:
    """Whether the sandbox's groups can freeze a child between its calls (cgroup v2's
    ``cgroup.freeze``, v1's ``freezer`` hierarchy)."""
    if not available():
        return False
    if _v2():  # every group below the root has its cgroup.freeze (Linux 5.2 on)
        return True
    return (ROOT / "freezer").is_dir() and os.access(_base("freezer"), os.W_OK)


def accounting_available() -> bool:
    """Whether the sandbox's groups count the CPU time of a child and all it starts (cgroup
    v2's ``cpu.stat``, v1's ``cpuacct`` hierarchy)."""
    if not available():
        return False
    return _v2() or ((ROOT / "cpuacct").is_dir() and os.access(_base("cpuacct"), os.W_OK))


def usage_file(paths: list[str]) -> str | None:
    """The file that counts the CPU time of the groups ``paths`` (one child's)."""
    name = "cpu.stat" if _v2() else "cpuacct.usage"  # v1's cpu.stat counts throttling only
    for path in dict.fromkeys(paths):
        if os.path.exists(file := os.path.join(path, name)):
            return file
    return None


def read_usage(fd: int) -> int:
    """The CPU nanoseconds a child's group has used, from its ``usage_file`` held open (-1
    where it cannot be read)."""
    try:
        text = os.pread(fd, 512, 0)
    except OSError:
        return -1
    if text[:10] == b"usage_usec":  # cgroup v2's cpu.stat
        return int(text.split(None, 2)[1]) * 1000
    return int(text) if text.strip().isdigit() else -1


def freezer_files(paths: list[str]) -> list[str]:
    """The files that freeze the groups ``paths`` (one child's): v2's ``cgroup.freeze`` in
    each, v1's ``freezer.state`` in its freezer group."""
    out = []
    for path in dict.fromkeys(paths):
        for name in ("cgroup.freeze", "freezer.state"):
            if os.path.exists(file := os.path.join(path, name)):
                out.append(file)
    return out


def freeze(files: list[str], frozen: bool) -> None:
    """Freeze (or thaw) a child's groups by their ``freezer_files``: its every process stops
    where it is until thawed."""
    for file in files:
        value = (b"1" if frozen else b"0") if file.endswith("cgroup.freeze") else (
            b"FROZEN" if frozen else b"THAWED")
        with suppress(OSError):
            fd = os.open(file, os.O_WRONLY)
            try:
                os.write(fd, value)
            finally:
                os.close(fd)


def make(tag: str) -> dict[str, str] | None:
    """A group per controller for one template (``{"memory": path, "pids": path, "cpu":
    path}``, one and the same path on cgroup v2; ``cpu`` only where available), or None where
    the machine does not allow it. Groups left by processes that are gone are removed
    first."""
    if not available():
        return None
    kinds = _kinds()
    bases = {kind: _base(kind) for kind in kinds}
    _sweep(set(bases.values()))
    out: dict[str, str] = {}
    try:
        for kind, base in bases.items():
            path = base / f"{PREFIX}{os.getpid()}-{tag}"
            path.mkdir(exist_ok=True)
            out[kind] = str(path)
        if _v2():
            (Path(out["memory"]) / "cgroup.subtree_control").write_text(
                " ".join(f"+{k}" for k in kinds))
    except OSError:
        for made in out.values():
            remove(made)
        return None
    return out


def _kinds() -> list[str]:
    """The controllers (v1 hierarchies) the sandbox's groups are made in."""
    kinds = [*REQUIRED, *(k for k in OPTIONAL if cpu_available())]
    if not _v2():
        kinds += [k for k, there in (("freezer", freezer_available()),
                                     ("cpuacct", accounting_available())) if there]
    return kinds


def sweep() -> None:
    """Remove the groups of processes that are gone (a worker killed mid-match, a tool
    killed), thawing what they left frozen: it then dies."""
    if available():
        _sweep({_base(kind) for kind in _kinds()})


def _sweep(bases: set[Path]) -> None:
    for base in bases:
        # Other processes sweep at the same time: a group may vanish under the walk.
        with suppress(OSError):
            for stale in list(base.glob(f"{PREFIX}*")):
                owner = stale.name.removeprefix(PREFIX).split("-")[0]
                if owner.isdigit() and not Path(f"/proc/{owner}").exists():
                    remove(str(stale))


def remove(path: str) -> None:
    """Remove a group and the groups below it (each must hold no process any more), thawing
    each first: a process frozen there cannot die (not even of a SIGKILL) until thawed."""
    folders = [folder for folder, _, _ in os.walk(path, topdown=False)]  # deepest first
    freeze(freezer_files(folders), False)
    for folder in folders:
        with suppress(OSError):  # one gone meanwhile (another's sweep) is no error
            os.rmdir(folder)


def enter(groups: dict[str, str], name: str, pid: int, cpus: float | None = None
          ) -> list[str]:
    """Make the groups ``name`` below ``groups`` and put process ``pid`` in them (it and what
    it starts then count together), held to ``cpus`` CPUs at once where the cpu controller
    is there; the paths made."""
    made = []
    for path in dict.fromkeys(groups.values()):
        child = Path(path) / name
        with suppress(OSError):
            child.mkdir(exist_ok=True)
            if cpus:
                quota = str(max(1000, int(cpus * PERIOD_US)))
                for file, value in (("cpu.cfs_period_us", str(PERIOD_US)),
                                    ("cpu.cfs_quota_us", quota),
                                    ("cpu.max", f"{quota} {PERIOD_US}")):
                    if (child / file).exists():
                        (child / file).write_text(value)
            (child / "cgroup.procs").write_text(str(pid))
            made.append(str(child))
    return made


def unthrottle(paths: list[str]) -> None:
    """Lift the CPU quota of the groups ``paths`` and thaw them (a child's, as it is killed:
    its processes then exit without waiting for the quota's next slice, or for a thaw)."""
    freeze(freezer_files(paths), False)
    for path in paths:
        for name, value in (("cpu.cfs_quota_us", "-1"), ("cpu.max", "max")):
            if os.path.exists(os.path.join(path, name)):
                with suppress(OSError), open(os.path.join(path, name), "w") as f:
                    f.write(value)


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
