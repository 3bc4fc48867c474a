"""The sandbox: where an untrusted strategy plays, fenced from the tool and from other matches.

A *template* is a fresh Python process, started (``exec``) before any match: it holds no
store, no enemy, no game state, only the tool and its plugins, imported. Each seat of each
match asks it for one *child*, forked from it, which plays one strategy for one match and is
killed when the match ends. Where the machine allows, the template runs inside bubblewrap
(``bwrap``: new PID, network, IPC and mount namespaces; the system and the Python
environment read-only; an empty private ``/tmp``; no view of the results database, the
working directory or ``$HOME``; dying with its parent), and each child is confined further:
a PID namespace of its own (every process it starts dies with it), its own mount, network
and IPC namespaces, a small ``/tmp`` of its own, resource limits (processes, file size, CPU
seconds, open files, memory, a share of the CPUs), an unprivileged user when the tool runs as
root, a user namespace of its own (no capability left), no new privileges, and memory no other
process may read.

The template only ever holds what is public: the plugins, and each seat's spec and the arena
as both teams see it. A seat's secrets (its generator's seed, its own team's copy of the
arena) go from the engine straight to that seat's child, over the child's own connection,
once the child exists.

``protections()`` says which of these the machine gives; ``LEVELS`` names the levels a run
records.
"""

from __future__ import annotations

import atexit
import ctypes
import gc
import hashlib
import json
import os
import resource
import select
import shutil
import signal
import site
import socket
import subprocess
import sys
import threading
from collections.abc import Iterable
from contextlib import suppress
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from tournament.errors import ToolError
from tournament.play import cgroups

LEVELS = ("sandbox", "namespaces", "process")
"""How strongly a run's untrusted strategies were fenced: ``sandbox`` (bubblewrap and every
per-child fence), ``namespaces`` (the per-child fences without bubblewrap's view of the
file system), ``process`` (a process of their own under resource limits only)."""

NOBODY = 65534
"""The unprivileged user a child drops to when the tool runs as root."""

MAX_PROCESSES = 32
"""Processes (threads included) a child may have at once."""
MAX_FILE_BYTES = 16 << 20
"""Largest file a child may write (in its private ``/tmp``)."""
MAX_OPEN_FILES = 64
"""Open files a child may hold."""
SPARES = 2
"""Children a template keeps made and fenced ahead of their matches (a match's two seats)."""
MAX_TMP_BYTES = 64 << 20
"""Size of the ``/tmp`` of a child's own (memory, counted against the child's limit)."""
MAX_TMP_FILES = 4096
"""Files and folders a child's ``/tmp`` may hold."""
MAX_CPUS = 1.0
"""CPUs a child and everything it starts may use at once (where control groups allow)."""

CAPABILITIES = ("CAP_SYS_ADMIN", "CAP_SETUID", "CAP_SETGID", "CAP_KILL")
"""All the template keeps of root's capabilities inside bubblewrap (as root): new namespaces
and a ``/tmp`` for each child (``CAP_SYS_ADMIN``), its drop to ``NOBODY`` (``CAP_SETUID``,
``CAP_SETGID``), and killing its children once they run as ``NOBODY`` (``CAP_KILL``)."""
CAPABILITY_BITS = {"CAP_KILL": 5, "CAP_SETGID": 6, "CAP_SETUID": 7, "CAP_SYS_ADMIN": 21}
"""Each capability's bit in the kernel's capability sets."""
SHARED_PLACES = ("/var/tmp", "/dev/shm", "/run/lock", "/dev/mqueue")
"""Folders beside ``/tmp`` other processes may write to; a child covers each it sees with an
empty, read-only file system of its own."""

_CLONE_NEWNS, _CLONE_NEWUSER, _CLONE_NEWPID = 0x00020000, 0x10000000, 0x20000000
_CLONE_NEWNET, _CLONE_NEWIPC = 0x40000000, 0x08000000
_MS_REC, _MS_PRIVATE = 0x4000, 1 << 18
_MS_RDONLY, _MS_NOSUID, _MS_NODEV, _MS_NOEXEC = 1, 2, 4, 8
_MS_REMOUNT, _MS_BIND = 32, 4096
_PR_SET_PDEATHSIG, _PR_SET_DUMPABLE, _PR_SET_NO_NEW_PRIVS = 1, 4, 38
_PR_SET_CHILD_SUBREAPER = 36

PLUGINS_BY_HAND_ENV = "TOURNAMENT_SANDBOX_PLUGINS"
"""How the template learns the plugins this process registered by hand (module, attribute)."""

CGROUPS_ENV = "TOURNAMENT_SANDBOX_CGROUPS"
"""How the template learns where its control groups are (set by the tool)."""

LEVEL_ENV = "TOURNAMENT_SANDBOX_LEVEL"
"""How the template learns the level it runs at (set by the tool when it starts one)."""

KEEP_ENV = "TOURNAMENT_SANDBOX_KEEP"
"""How the template learns what under ``/tmp`` its children must still read (a plugin's code,
a file ``expose`` names), once each has covered ``/tmp`` with its own."""

PASSED_ENV = ("TOURNAMENT_PLUGINS", "TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD", "PATH")
"""The tool's environment variables a template gets (beside the thread-count and locale
settings of ``PASSED_ENV_PREFIXES``): nothing else of the tool's environment reaches it."""
PASSED_ENV_PREFIXES = ("OMP_", "OPENBLAS_", "MKL_", "LANG", "LC_")
"""Prefixes of the environment variables a template gets: thread counts and locale."""

PUBLIC_FIELDS = ("spec", "source", "label", "team", "oracle", "memory_limit", "cpu_limit",
                 "probe", "board")
"""The fields of a seat's request the template gets, all public: how to make the strategy,
its limits, and (``board``) the arena as both teams see it, to warm the tool's own
strategies on. Everything else (``seed``, the team's ``arena``) goes to the child alone."""


def public(request: dict[str, Any]) -> dict[str, Any]:
    """The part of a seat's request a template may hold (``PUBLIC_FIELDS``)."""
    return {k: request[k] for k in PUBLIC_FIELDS if k in request}

_libc = ctypes.CDLL(None, use_errno=True)


def _call(name: str, *args: Any) -> bool:
    """A libc call; whether it succeeded."""
    return getattr(_libc, name)(*args) == 0


# -- what the machine allows ----------------------------------------------------------------


@dataclass(frozen=True)
class Protections:
    """Which fences this machine gives an isolated strategy."""

    bwrap: str | None
    """The bubblewrap binary, if it is installed and works here."""
    namespaces: bool
    """Whether a child gets PID, mount, network and IPC namespaces of its own."""
    drop_user: bool
    """Whether a child runs as an unprivileged user (the tool runs as root)."""
    missing: tuple[str, ...] = field(default=())
    """In plain words, what is missing."""
    cgroups: bool = False
    """Whether a child's memory and processes are limited for it and all it starts together
    (control groups), not per process only."""

    @property
    def level(self) -> str:
        """The level (``LEVELS``) these protections make."""
        if self.bwrap and self.namespaces:
            return "sandbox"
        return "namespaces" if self.namespaces else "process"


@cache
def protections() -> Protections:
    """The protections this machine gives (probed once per process)."""
    missing = []
    bwrap, why = _working_bwrap()
    if bwrap is None:
        missing.append(why or "bubblewrap (Debian/Ubuntu package 'bubblewrap'): without it a "
                       "strategy sees the machine's files as its user may")
    import platform

    root = os.geteuid() == 0
    namespaces = (root or bwrap is not None) and platform.machine() in _SYS_CLONE
    if not namespaces:
        missing.append("PID, mount and network namespaces (needs bubblewrap or root): "
                       "processes a strategy starts may outlive its match, and it may use "
                       "the network")
    groups = cgroups.available()
    if not groups:
        missing.append("control groups (root, with /sys/fs/cgroup writable): memory and "
                       "processes are limited per process, not for a strategy's whole sandbox")
    return Protections(bwrap, namespaces, root, tuple(missing), groups)


def refusal(isolation: str) -> str | None:
    """Why a run under ``isolation`` may not start here (None: it may): ``sandbox`` insists
    on bubblewrap."""
    if isolation == "sandbox" and protections().level != "sandbox":
        return ("isolation 'sandbox' needs bubblewrap (Debian/Ubuntu package 'bubblewrap'); "
                "missing: " + "; ".join(protections().missing))
    return None


def level_of(isolation: str) -> str:
    """The level (``LEVELS``, or ``none``) strategies that play isolated under ``isolation``
    get on this machine; what a run records."""
    return "none" if isolation == "none" else protections().level


def _working_bwrap() -> tuple[str | None, str | None]:
    """The bubblewrap binary if it works here and leaves the sandbox no capability beyond
    ``CAPABILITIES``; else None and why (None: it is not installed)."""
    path = shutil.which("bwrap")
    if path is None or not sys.platform.startswith("linux"):
        return None, None
    try:
        done = subprocess.run([path, *_bwrap_args(()), "cat", "/proc/self/status"],
                              stdin=subprocess.DEVNULL, capture_output=True, timeout=20,
                              check=False)
    except (OSError, subprocess.SubprocessError):
        return None, None
    if done.returncode != 0:
        return None, None
    extra = _capabilities(done.stdout.decode(errors="replace")) & ~_allowed_capabilities()
    if extra and os.geteuid() == 0:  # else they are a user namespace's, over nothing else
        return None, (f"bubblewrap leaves the sandbox capabilities it was not asked for "
                      f"({extra:#x}): without it a strategy sees the machine's files as its "
                      "user may")
    return path, None


def _capabilities(status: str) -> int:
    """The effective capabilities in a ``/proc/<pid>/status`` text (all of them if unread)."""
    for line in status.splitlines():
        if line.startswith("CapEff:"):
            return int(line.split()[1], 16)
    return -1


def _allowed_capabilities() -> int:
    return sum(1 << CAPABILITY_BITS[name] for name in CAPABILITIES)


def _kept_capabilities() -> list[str]:
    """``CAPABILITIES`` this process may hand on (those in its bounding set): bubblewrap asked
    for one outside it keeps every capability instead."""
    try:
        with open("/proc/self/status") as f:
            bounding = next(int(line.split()[1], 16) for line in f if line.startswith("CapBnd:"))
    except (OSError, StopIteration, ValueError):
        bounding = 0
    wanted = CAPABILITIES if os.geteuid() == 0 else ("CAP_SYS_ADMIN",)  # no drop, same user
    return [name for name in wanted if bounding >> CAPABILITY_BITS[name] & 1]


def _bwrap_args(binds: Iterable[str], hidden: Iterable[str] = (), chdir: str = "/tmp",
                writable: dict[str, str] | None = None) -> list[str]:
    args = ["--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts",
            "--unshare-cgroup-try", "--die-with-parent", "--new-session", "--cap-drop", "ALL"]
    for name in _kept_capabilities():
        args += ["--cap-add", name]
    if os.geteuid() != 0:  # as root the children drop to NOBODY, which needs real uids
        args.insert(0, "--unshare-user")
    args += ["--perms", "1777", "--tmpfs", "/tmp"]
    for top in ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32", "/etc"):
        if not os.path.islink(top):
            args += ["--ro-bind-try", top, top]
        elif os.path.exists(top):
            args += ["--symlink", os.readlink(top), top]
    tops = ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32", "/etc")
    paths = sorted(p for p in set(binds) if os.path.exists(p))
    kept = [p for p in paths if not any(p != q and p.startswith(q.rstrip("/") + "/")
                                        for q in (*paths, *tops))]
    made: set[str] = set()
    for path in [*kept, os.path.join(chdir, "x")]:  # the folders above each, readable by all
        for parent in reversed(Path(path).parents[:-1] if len(Path(path).parents) > 1 else ()):
            name = str(parent)
            if name not in made and name != "/tmp" and not any(
                    name == t or name.startswith(t + "/") for t in tops):
                made.add(name)
                args += ["--perms", "0755", "--dir", name]
    for path in kept:
        args += ["--ro-bind", path, path]
    for path in hidden:
        if os.path.exists(path):
            args += ["--ro-bind", "/dev/null", path]
    for host, inside in (writable or {}).items():
        args += ["--bind", host, inside]
    args += ["--proc", "/proc", "--dev", "/dev", "--chdir", chdir, "--setenv", "HOME", "/tmp",
             "--setenv", "TMPDIR", "/tmp"]
    return args


# -- the template, seen from the tool --------------------------------------------------------


def _python_paths() -> list[str]:
    """What the template must read: the interpreter, its environments, the tool, the
    plugins' code (never the working directory or a database unless a plugin lives there)."""
    # here, not at the top: the package's own folder, and the plugin manager (its registry
    # imports this module)
    import tournament
    from tournament.plugins.manager import get_plugin_manager

    paths = {sys.prefix, sys.base_prefix, sys.exec_prefix, os.path.realpath(sys.executable)}
    paths.update(site.getsitepackages())
    with suppress(AttributeError):
        paths.add(site.getusersitepackages())
    for module_name in ("tournament", "tournament.strategies", "tournament.arenas"):
        module = sys.modules.get(module_name)
        where = getattr(module, "__file__", None) if module is not None else None
        if where:
            paths.add(str(Path(where).resolve().parent))
    if tournament.__file__:
        paths.add(str(Path(tournament.__file__).resolve().parent))
    for plugin in get_plugin_manager().get_plugins():
        paths.update(_code_root(plugin))
    return sorted(p for p in paths if p and os.path.exists(p))


def _code_root(module: Any) -> list[str]:
    """The folder holding a plugin module's top-level package (or the module's file)."""
    name = getattr(module, "__name__", "")
    top = sys.modules.get(name.split(".")[0]) if name else None
    file = getattr(top, "__file__", None) or getattr(module, "__file__", None)
    if not file:
        return []
    path = Path(file).resolve()
    return [str(path.parent if path.name == "__init__.py" else path)]


def _plugins_by_hand() -> list[list[str | None]]:
    """The plugins registered in this process by hand (not built in, not named by
    ``TOURNAMENT_PLUGINS``, not installed), as (name, module, attribute or None; ``Cls()``
    for an instance of a module-level class made without arguments): the
    template imports them the same way. One that cannot be imported (a class made inside a
    function) cannot play isolated, and its strategies fail to start there, saying so."""
    import types

    # here, not at the top: the plugin manager's registry imports this module
    from tournament.plugins.manager import DEFAULT_PLUGINS, PLUGINS_ENV, get_plugin_manager

    pm = get_plugin_manager()
    named = {m.strip() for m in os.environ.get(PLUGINS_ENV, "").split(",")}
    installed = {id(p) for p, _ in pm.list_plugin_distinfo()}
    out: list[list[str | None]] = []
    for name, plugin in pm.list_name_plugin():
        if name in DEFAULT_PLUGINS or name in named or id(plugin) in installed:
            continue
        if isinstance(plugin, types.ModuleType):
            out.append([name, plugin.__name__, None])
            continue
        module = sys.modules.get(getattr(type(plugin), "__module__", "") or "")
        if isinstance(plugin, type):
            module = sys.modules.get(plugin.__module__)
        for attr, value in list(vars(module).items()) if module is not None else []:
            if value is plugin:
                assert module is not None  # the value was found in it
                out.append([name, module.__name__, attr])
                break
        else:
            cls = type(plugin)
            if module is not None and getattr(module, cls.__qualname__, None) is cls:
                out.append([name, module.__name__, cls.__qualname__ + "()"])
    return out


def _register_by_hand() -> None:  # pragma: no cover - in the template
    import importlib

    # here, not at the top: the plugin manager's registry imports this module
    from tournament.plugins.manager import get_plugin_manager

    pm = get_plugin_manager()
    for name, module_name, attr in json.loads(os.environ.get(PLUGINS_BY_HAND_ENV, "[]")):
        module = importlib.import_module(module_name)
        if attr is None:
            plugin = module
        elif attr.endswith("()"):
            plugin = getattr(module, attr[:-2])()
        else:
            plugin = getattr(module, attr)
        if pm.get_plugin(name) is None and not pm.is_registered(plugin):
            pm.register(plugin, name=name)


def _import_roots() -> list[str]:
    """sys.path entries the template needs to import what this process imports (the
    working directory only where it is on the path: ``python -m``, or a plugin there)."""
    out = []
    for entry in sys.path:
        entry = entry or os.getcwd()
        if os.path.isdir(entry):
            out.append(os.path.realpath(entry))
    return out


EXPOSED: set[str] = set()
"""Files every sandbox started from now on may read (those strategies' specs name: a
policy's code and weights); ``expose`` adds one."""


def expose(path: str | os.PathLike[str]) -> None:
    """Let sandboxes started from now on read ``path``, a file or folder (at its absolute
    path)."""
    EXPOSED.add(os.path.abspath(path))


def expose_module(name: str) -> None:
    """Let sandboxes read an imported module's code: its top-level package's folder (what
    the module imports beside it), or the module's file when it stands alone."""
    top = sys.modules.get(name.split(".")[0])
    file = getattr(top, "__file__", None)
    if file and os.path.isfile(file):
        expose(os.path.dirname(file) if hasattr(top, "__path__") else file)


HIDDEN: set[str] = set()
"""Files no sandbox may see even where a folder it reads holds them (the results database:
``hide`` adds one)."""


def hide(path: str | os.PathLike[str]) -> None:
    """Keep ``path`` (and its SQLite journal files) out of every sandbox started from now on."""
    real = os.path.realpath(path)
    HIDDEN.update({real, real + "-wal", real + "-shm", real + "-journal"})


class SandboxError(ToolError):
    """The sandbox could not be started or could not start a child."""


BLAS_THREADS = {name: "1" for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                       "MKL_NUM_THREADS", "BLIS_NUM_THREADS")}
"""numpy's BLAS on one thread in the template and its children: a child is made by a bare
``clone``, which runs no fork handlers, so a thread pool the template started would be one
the child believes it has (a 400 x 400 product then waited for it for good); and a child
gets one CPU anyway."""


class Template:
    """A clean process, made before any match, that forks one fenced child per seat."""

    def __init__(self, *, hidden: Iterable[str] = (), use_bwrap: bool = True) -> None:
        self.protections = protections()
        parent, child = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        env = {k: v for k, v in os.environ.items()
               if k in PASSED_ENV or k.startswith(PASSED_ENV_PREFIXES)}
        env["PYTHONPATH"] = os.pathsep.join(_import_roots())
        named = os.environ.get("TOURNAMENT_PLUGINS", "")
        if named:  # the template starts elsewhere: paths to plugin files made absolute
            env["TOURNAMENT_PLUGINS"] = ",".join(
                os.path.abspath(m.strip()) if m.strip().endswith(".py") or os.sep in m else m
                for m in named.split(","))
        by_hand = _plugins_by_hand()
        for _, module_name, _ in by_hand:
            expose_module(str(module_name))
        env[PLUGINS_BY_HAND_ENV] = json.dumps(by_hand)
        env.update(PYTHONDONTWRITEBYTECODE="1", PYTHONNOUSERSITE="1", HOME="/tmp",
                   TMPDIR="/tmp", **BLAS_THREADS)
        # -s: no user site folder; -P: no working directory on the path (Python 3.11+).
        flags = ["-s", "-P"] if sys.version_info >= (3, 11) else ["-s"]
        command = [sys.executable, *flags, "-c",
                   "import sys; from tournament.play.sandbox import serve; serve(int(sys.argv[1]))",
                   str(child.fileno())]
        self.bwrap = self.protections.bwrap if use_bwrap else None
        spaces = self.protections.namespaces
        self.level = "sandbox" if self.bwrap and spaces else (
            "namespaces" if spaces and os.geteuid() == 0 else "process")
        env[LEVEL_ENV] = self.level
        env[KEEP_ENV] = json.dumps(_under_tmp([
            *_python_paths(), *_import_roots(),
            *(e for e in EXPOSED if os.path.realpath(e) not in HIDDEN)]))
        inside = self._make_groups(env)
        if self.bwrap:
            # The working directory is where children start, but it holds only what is bound
            # there: plugins' code and the files strategies' specs name (``expose``).
            cwd = os.path.realpath(os.getcwd())
            binds = [*_python_paths(), *(r for r in _import_roots() if r != cwd),
                     *(e for e in EXPOSED if os.path.realpath(e) not in HIDDEN)]
            command = [self.bwrap, *_bwrap_args(binds, {*hidden, *HIDDEN}, cwd, inside), "--",
                       *command]
        self.process = subprocess.Popen(
            command, pass_fds=[child.fileno()], stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
            cwd="/tmp" if os.path.isdir("/tmp") else None,
            preexec_fn=None if self.bwrap else die_with_parent, start_new_session=True)
        child.close()
        self.control = parent
        self.lock = threading.Lock()
        ready = self._receive(timeout=120)
        if not ready.get("ready"):
            raise SandboxError(f"the sandbox did not start: {ready.get('error', 'no answer')}")
        extra = int(ready.get("capabilities", -1)) & ~_allowed_capabilities()
        if self.bwrap and os.geteuid() == 0 and extra:
            self.close()
            raise SandboxError(f"the sandbox holds capabilities it was not given ({extra:#x})")

    def _make_groups(self, env: dict[str, str]) -> dict[str, str]:
        """The template's control groups, where the machine allows them, told to it in
        ``env``; where it sees each (host path -> its path)."""
        self.groups = cgroups.make(f"{id(self):x}") if self.protections.cgroups else None
        self.freezers: dict[int, tuple[list[str], str | None]] = {}
        """Per child handle: the files that freeze it and count its CPU time (``freezer``)."""
        inside: dict[str, str] = {}
        if self.groups:
            for host in dict.fromkeys(self.groups.values()):
                inside[host] = (f"/run/roboflag-cgroups/{len(inside)}" if self.bwrap else host)
            env[CGROUPS_ENV] = json.dumps({k: inside[v] for k, v in self.groups.items()})
        return inside

    def _receive(self, timeout: float | None = None) -> dict[str, Any]:
        self.control.settimeout(timeout)
        try:
            data = self.control.recv(1 << 16)
        except (OSError, TimeoutError):
            data = b""
        if not data:
            err = b""
            if self.process.poll() is not None and self.process.stderr is not None:
                err = self.process.stderr.read()[-2000:]
            return {"error": "the sandbox's template process ended"
                    + (f": {err.decode(errors='replace').strip()}" if err else "")}
        return json.loads(data)

    def start_child(self, request: dict[str, Any]) -> tuple[socket.socket, int]:
        """A child for one seat: its end of a fresh connection, and the child's handle. The
        template gets the request's public fields only; the child waits for the rest on the
        connection (``tournament.play.seats`` sends it)."""
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        with self.lock:
            try:
                socket.send_fds(self.control, [json.dumps(public(request)).encode()],
                                [theirs.fileno()])
            except OSError as exc:
                ours.close()
                raise SandboxError(f"the sandbox's template is gone: {exc}") from None
            finally:
                theirs.close()
            answer = self._receive(timeout=60)
        if "child" not in answer:
            ours.close()
            raise SandboxError(str(answer.get("error", "no child")))
        self._note_groups([int(answer["child"])], answer.get("groups"))
        return ours, int(answer["child"])

    def start_children(self, requests: list[dict[str, Any]]
                       ) -> list[tuple[socket.socket, int]]:
        """Children for several seats in one exchange, in order."""
        pairs = [socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM) for _ in requests]
        with self.lock:
            try:
                batch = [public(request) for request in requests]
                socket.send_fds(self.control, [json.dumps({"batch": batch}).encode()],
                                [theirs.fileno() for _, theirs in pairs])
            except OSError as exc:
                for ours, _ in pairs:
                    ours.close()
                raise SandboxError(f"the sandbox's template is gone: {exc}") from None
            finally:
                for _, theirs in pairs:
                    theirs.close()
            answer = self._receive(timeout=60)
        if "children" not in answer:
            for ours, _ in pairs:
                ours.close()
            raise SandboxError(str(answer.get("error", "no child")))
        self._note_groups([int(h) for h in answer["children"]], answer.get("groups"))
        return [(ours, int(h)) for (ours, _), h in zip(pairs, answer["children"], strict=True)]

    def _note_groups(self, handles: list[int], names: Any) -> None:
        """Keep the freezer files of the children ``handles`` (their groups ``names``, as the
        template made them below this template's groups)."""
        if not self.groups or not isinstance(names, list) or len(names) != len(handles):
            return
        for handle, name in zip(handles, names, strict=True):
            if isinstance(name, str) and name.startswith("child-") and name[6:].isdigit():
                paths = [os.path.join(path, name) for path in self.groups.values()]
                self.freezers[handle] = (cgroups.freezer_files(paths),
                                         cgroups.usage_file(paths))

    def freezer(self, handle: int) -> tuple[list[str], str | None]:
        """The files that freeze the child ``handle`` (none where the machine has no freezer)
        and the file that counts its CPU time (None where none does)."""
        return self.freezers.get(handle, ([], None))

    def ended(self, handle: int) -> str | None:
        """How a child ended, in words (None: the template knows no such child)."""
        with self.lock:
            try:
                self.control.send(json.dumps({"ended": handle}).encode())
            except OSError:
                return None
            answer = self._receive(timeout=10)
        value = answer.get("ended")
        return str(value) if value else None

    def kill(self, handle: int) -> None:
        """Kill a child and every process it started."""
        cgroups.freeze(self.freezers.pop(handle, ([], None))[0], False)  # frozen, it cannot die
        with self.lock, suppress(OSError):
            self.control.send(json.dumps({"kill": handle}).encode())

    def alive(self) -> bool:
        """Whether the template process still runs."""
        return self.process.poll() is None

    def close(self) -> None:
        """End the template and with it every child."""
        with suppress(OSError):
            self.control.close()
        for files, _ in self.freezers.values():  # a frozen process takes no SIGKILL (v1)
            cgroups.freeze(files, False)
        with suppress(ProcessLookupError, PermissionError):
            os.killpg(self.process.pid, signal.SIGKILL)
        with suppress(ProcessLookupError):
            self.process.kill()
        self.process.wait()
        if self.process.stderr is not None:
            self.process.stderr.close()
        for path in dict.fromkeys((self.groups or {}).values()):
            cgroups.remove(path)


def _under_tmp(paths: Iterable[str]) -> list[str]:
    """Those of ``paths`` below ``/tmp`` (none inside another), parents first."""
    real = sorted({os.path.realpath(p) for p in paths if os.path.exists(p)})
    inside = [p for p in real if p.startswith("/tmp/")]
    return [p for p in inside if not any(p.startswith(q + "/") for q in inside)]


def die_with_parent() -> None:  # pragma: no cover - in a child (before exec, or a worker)
    """Have the kernel kill this process when its parent ends, even killed (Linux only)."""
    if sys.platform.startswith("linux"):
        _libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)


_templates: dict[tuple[Any, ...], Template] = {}


def shared_template(hidden: Iterable[str] = ()) -> Template:
    """This process's template (started on first use, anew after a fork, if it died, or
    when this process's plugins changed)."""
    # here, not at the top: the plugin manager's registry imports this module
    from tournament.plugins.manager import get_plugin_manager

    plugins = tuple(name for name, _ in get_plugin_manager().list_name_plugin())
    key = (os.getpid(), tuple(sorted({*hidden, *HIDDEN})), plugins, tuple(sorted(EXPOSED)))
    template = _templates.get(key)
    if template is None or not template.alive():
        for old_key in [k for k in _templates if k[0] != os.getpid()]:
            _templates.pop(old_key)  # a forked parent's: not ours to use or close
        for old_key in [k for k in _templates if k[0] == os.getpid()]:
            _templates.pop(old_key).close()  # made for other plugins
        template = _templates[key] = Template(hidden=hidden)
        if not _templates_closed_at_exit:
            atexit.register(close_templates)
            _templates_closed_at_exit.append(True)
    return template


_templates_closed_at_exit: list[bool] = []


def close_templates() -> None:
    """End this process's templates."""
    for key in [k for k in _templates if k[0] == os.getpid()]:
        _templates.pop(key).close()


# -- inside the template -----------------------------------------------------------------------


def serve(fd: int) -> None:  # pragma: no cover - the template's main, in its own process
    """The template's loop: fork a child per request, kill children on request."""
    control = socket.socket(fileno=fd)
    served = _Served(control, *_set_up(control))
    while True:
        try:
            message, fds, _, _ = socket.recv_fds(control, 1 << 22, 8)
        except OSError:
            break
        if not message:
            break
        _reap(served.children)
        request = json.loads(message)
        if "kill" in request:
            served.kill(int(request["kill"]), fds)
        elif "ended" in request:  # how a child ended, once it has
            served.ended(int(request["ended"]))
        else:
            served.hand_out(request, fds)
            del request, message
            served.refill()
    served.close()
    os._exit(0)


def _set_up(control: socket.socket) -> tuple[str, Any]:  # pragma: no cover - in the template
    """Fence the template, load the plugins and say it is ready (its level and capabilities);
    (the level, the strategy registry). Any fault is told, and the template ends."""
    level = "process"
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        _libc.prctl(_PR_SET_DUMPABLE, 0, 0, 0, 0)
        _libc.prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
        # here, not at the top: the plugin manager's registry imports this module
        from tournament.plugins.manager import shared_strategy_registry

        _register_by_hand()
        _GROUPS.update(json.loads(os.environ.get(CGROUPS_ENV) or "{}"))
        level = os.environ.get(LEVEL_ENV, "process")
        _KEEP.extend(json.loads(os.environ.get(KEEP_ENV) or "[]"))
        for name in (PLUGINS_BY_HAND_ENV, CGROUPS_ENV, LEVEL_ENV, KEEP_ENV):  # not theirs
            os.environ.pop(name, None)
        registry = shared_strategy_registry()
        _preload()
        with open("/proc/self/status") as f:
            capabilities = _capabilities(f.read())
        control.send(json.dumps({"ready": True, "level": level,
                                 "capabilities": capabilities}).encode())
    except BaseException as exc:
        with suppress(OSError):
            control.send(json.dumps({"error": f"{type(exc).__name__}: {exc}"}).encode())
        os._exit(1)
    return level, registry


class _Served:  # pragma: no cover - in the template
    """The template's state: its children by handle, the spares made ahead, what it warmed."""

    def __init__(self, control: socket.socket, level: str, registry: Any) -> None:
        self.control, self.level, self.registry = control, level, registry
        self.children: dict[int, int] = {}
        self.warmed: set[str] = set()
        self.spares: list[tuple[int, socket.socket, int]] = []
        self.generation = self.count = 0

    def kill(self, handle: int, fds: list[int]) -> None:
        """Kill the child of ``handle`` (unless it was reaped: its pid may be another's)."""
        pid = self.children.pop(handle, None)
        if pid is not None and _ENDINGS.pop(pid, None) is None:
            _kill(pid)
        for fd_ in fds:
            os.close(fd_)

    def ended(self, handle: int) -> None:
        """Tell how the child of ``handle`` ended."""
        pid = self.children.pop(handle, None)
        self.control.send(json.dumps({"ended": _ending(pid) if pid else None}).encode())

    def hand_out(self, request: dict[str, Any], fds: list[int]) -> None:
        """A child for each seat of the request (one, or a ``batch``), each given its
        public request and its match's socket; their handles, or the fault, told."""
        batch = request.get("batch", [request])
        held = list(fds)  # the matches' sockets, closed here as soon as each child has its own
        try:
            handles, groups = [], []
            for one, fd_ in zip(batch, fds, strict=True):
                pid, sock = self._child(one)
                groups.append(f"child-{pid}" if pid in _CHILD_GROUPS else None)
                memory = one.get("memory_limit")
                cgroups.limit(_CHILD_GROUPS.get(pid, []),
                              int(memory) << 20 if memory else None, MAX_PROCESSES)
                socket.send_fds(sock, [json.dumps(public(one)).encode()], [fd_])
                sock.close()
                held.remove(fd_)
                os.close(fd_)
                self.count += 1
                self.children[self.count] = pid
                handles.append(self.count)
            self.control.send(json.dumps(
                {"children": handles, "groups": groups} if "batch" in request
                else {"child": handles[0], "groups": groups}).encode())
        except BaseException as exc:
            self.control.send(json.dumps({"error": f"{type(exc).__name__}: {exc}"}).encode())
        finally:
            for fd_ in held:
                with suppress(OSError):
                    os.close(fd_)

    def _child(self, request: dict[str, Any]) -> tuple[int, socket.socket]:
        """A spare made after what ``request`` needs was warmed (spares made before are
        discarded), or a new child."""
        if _warm(request, self.registry, self.warmed):
            self.generation += 1  # the spares lack what was just built: made anew
        for pid, sock, _ in (s for s in self.spares if s[2] != self.generation):
            _kill(pid)
            sock.close()
        self.spares = [s for s in self.spares if s[2] == self.generation]
        pid, sock, _ = (self.spares.pop(0) if self.spares
                        else _spare(self.level, self.registry, self.generation))
        return pid, sock

    def refill(self) -> None:
        """Make spares while no request waits."""
        while len(self.spares) < SPARES and not select.select([self.control], [], [], 0)[0]:
            try:
                self.spares.append(_spare(self.level, self.registry, self.generation))
            except SandboxError:
                break  # said with the next request, which makes its child itself

    def close(self) -> None:
        """Kill every spare and child."""
        for pid, _sock, _ in self.spares:
            _kill(pid)
        for pid in self.children.values():
            _kill(pid)


_GROUPS: dict[str, str] = {}
"""In the template: its control groups (controller -> path), where it has them."""
_CHILD_GROUPS: dict[int, list[str]] = {}
"""In the template: each live child's control groups."""
_EMPTIED: list[str] = []
"""In the template: groups of children that ended, to be removed once empty."""
_KEEP: list[str] = []
"""In the template: what below ``/tmp`` its children must still read (``KEEP_ENV``)."""


def _preload() -> None:
    """Import what strategies import late, while the template can still read everything."""
    for name in ("scipy.sparse", "scipy.sparse.csgraph", "scipy.optimize", "scipy.spatial",
                 "ortools.linear_solver.python.model_builder_helper",
                 "ortools.graph.python.min_cost_flow", "tournament.play.simple",
                 "tournament.strategies.lp", "tournament.strategies.predictors"):
        with suppress(ImportError):
            __import__(name)


def _warm(request: dict[str, Any], registry: Any, warmed: set[str]) -> bool:
    """Before the first child of a built-in strategy on an arena, play one step of it in the
    template, so that every later child inherits the arena's derived structures (LP
    matrices, distances) instead of building them again. Only the tool's own code runs here:
    a plugin strategy, or a built-in one with a plugin part, is never warmed; and only on the
    arena as both teams see it (``board``, no scripted paths). ``warmed`` keeps a digest of
    each (spec, team, board) done. Whether it warmed anything."""
    import numpy as np

    # in the template only: importing this module loads no numpy until a template needs it
    from tournament.game.arena import arena_from_fields
    from tournament.game.team import Team
    from tournament.play.strategy import observe

    if "board" not in request or not request.get("spec") or not request.get("team"):
        return False
    key = hashlib.sha256(json.dumps([str(request["spec"]), str(request["team"]),
                                     request["board"]], sort_keys=True).encode()).hexdigest()
    if key in warmed or len(warmed) > 256:
        return False
    warmed.add(key)
    team = Team(request["team"])
    recipe = registry.recipe(request["spec"], team)
    if not recipe.builtin:
        return False
    with suppress(Exception):
        arena = arena_from_fields(request["board"])
        rng = np.random.default_rng(0)
        own = (arena.defenders if team is Team.DEFENDER else arena.attackers).sample(rng)
        enemy = (arena.attackers if team is Team.DEFENDER else arena.defenders).sample(rng)
        strategy = recipe.make()
        strategy.start(arena, team, rng)
        strategy.step(observe(0, own, np.ones(len(own), bool), enemy,
                              np.ones(len(enemy), bool), enemy, own))
    return True


def _reap(children: dict[int, int]) -> None:
    while True:
        try:
            pid, _status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            break
        cgroups.unthrottle(_CHILD_GROUPS.get(pid, []))
        _EMPTIED.extend(_CHILD_GROUPS.pop(pid, []))
        if pid in children.values():
            _ENDINGS[pid] = _status
            if len(_ENDINGS) > 4096:
                _ENDINGS.pop(next(iter(_ENDINGS)))
    for path in list(_EMPTIED):
        with suppress(OSError):
            os.rmdir(path)
            _EMPTIED.remove(path)


_ENDINGS: dict[int, int] = {}
"""In the template: the wait status of children reaped while their handle was still held."""


def _ending(pid: int, wait: float = 0.5) -> str:
    """How child ``pid`` ended, in words (waiting up to ``wait`` seconds for it to end)."""
    import time

    deadline = time.monotonic() + wait
    status = _ENDINGS.pop(pid, None)
    while status is None:
        with suppress(ChildProcessError):
            done, code = os.waitpid(pid, os.WNOHANG)
            if done:
                status = code
                break
        if time.monotonic() > deadline:
            _kill(pid)
            return "it closed its connection and was killed"
        time.sleep(0.005)
    _EMPTIED.extend(_CHILD_GROUPS.pop(pid, []))
    if os.WIFSIGNALED(status):
        name = signal.Signals(os.WTERMSIG(status)).name
        why = {"SIGKILL": " (its memory limit, or the kernel)", "SIGXCPU": " (its CPU time)",
               "SIGXFSZ": " (its file size limit)"}.get(name, "")
        return f"killed by {name}{why}"
    return f"exit code {os.WEXITSTATUS(status)}"


def _kill(pid: int) -> None:
    cgroups.unthrottle(_CHILD_GROUPS.get(pid, []))  # what it started dies at once
    with suppress(ProcessLookupError, PermissionError):
        os.kill(pid, signal.SIGKILL)


def _spare(level: str, registry: Any, generation: int) -> tuple[int, socket.socket, int]:
    """A child made ahead of its match, fenced and waiting for its request: (its pid as
    the template sees it, the template's end of its socket, the template's generation).
    Where the template may, the child is the first process of PID, mount, network and IPC
    namespaces of its own, made by one ``clone``."""
    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    spaces = _CLONE_NEWPID | _CLONE_NEWNS | _CLONE_NEWNET | _CLONE_NEWIPC
    # The template's objects out of the collector's reach: a child's collections then never
    # walk them, which would copy every page they lie on.
    gc.freeze()
    if level == "process":
        pid, fenced = os.fork(), False
    else:  # never a child with fewer fences than the level the run records
        pid, fenced = _clone(spaces), True
        if pid < 0:
            ours.close()
            theirs.close()
            raise SandboxError("the sandbox could not give a child namespaces of its own: "
                               f"{os.strerror(ctypes.get_errno()) or 'not on this machine'}")
    if pid == 0:
        ours.close()
        _child_main(theirs, fenced, registry)
    theirs.close()
    if _GROUPS:
        _CHILD_GROUPS[pid] = cgroups.enter(_GROUPS, f"child-{pid}", pid, MAX_CPUS)
    return pid, ours, generation


_SYS_CLONE = {"x86_64": 56, "aarch64": 220}


def _clone(flags: int) -> int:
    """``fork`` into new namespaces (``flags``) in one system call, with Python's own
    before- and after-fork work; -1 where the machine or the process may not."""
    import platform

    number = _SYS_CLONE.get(platform.machine())
    if number is None:
        ctypes.set_errno(0)
        return -1
    api = ctypes.pythonapi
    _libc.syscall.restype = ctypes.c_long
    api.PyOS_BeforeFork()
    pid = _libc.syscall(number, ctypes.c_ulong(flags | signal.SIGCHLD), None, None, None,
                        None)
    if pid == 0:
        api.PyOS_AfterFork_Child()
    else:
        api.PyOS_AfterFork_Parent()
    return int(pid)


def _child_main(waiting: socket.socket, spaces: bool, registry: Any) -> None:
    """The body of one seat's child: fence itself, wait for its request and the engine's
    connection, take its limits, then play (never returns)."""
    from multiprocessing.connection import Connection

    # in the child only: seats imports this module at its top
    from tournament.game.team import Team
    from tournament.play.seats import Recipe, play_child

    code = 0
    try:
        os.setsid()
        for keep in range(3):
            with suppress(OSError):
                os.dup2(os.open(os.devnull, os.O_RDWR), keep)
        keep_fd = waiting.fileno()
        os.closerange(3, keep_fd)
        os.closerange(keep_fd + 1, 1 << 16)
        fence(spaces)
        message, fds, _, _ = socket.recv_fds(waiting, 1 << 20, 1)
        waiting.close()
        if not message or not fds:
            os._exit(0)
        request, fd = json.loads(message), fds[0]
        limit(request.get("memory_limit"), request.get("cpu_limit"))
        _fresh_global_random()
        team = Team(request["team"]) if request.get("team") else None
        conn = Connection(fd)
        try:
            if request.get("source"):
                import importlib

                module, name = request["source"]
                cls = getattr(importlib.import_module(module), name)
                recipe = Recipe(str(request.get("label") or name), cls)
            else:
                recipe = registry.recipe(request["spec"], team)
        except Exception as exc:
            why = (f"the sandbox cannot make {request.get('label')!r} ({exc}); a plugin "
                   "registered by hand plays isolated only when the sandbox can import it: "
                   "define it at module level, or name its module in TOURNAMENT_PLUGINS")
            conn.send_bytes(json.dumps(why).encode() if request.get("probe") else
                            b"E" + json.dumps({"message": why}).encode())
            raise
        if not isinstance(recipe, Recipe):
            raise SandboxError("no recipe")
        play_child(conn, recipe, team or Team.DEFENDER, request)
    except BaseException:
        code = 1
    finally:
        os._exit(code)


def _fresh_global_random() -> None:
    """New seeds for the global generators (Python's, numpy's): a child inherits the
    template's, which would repeat in every match; the strategy's own generator is the one
    the engine gives it, and drawing from these shows as non-determinism."""
    import random

    import numpy as np

    random.seed(os.urandom(16))
    np.random.seed(int.from_bytes(os.urandom(4), "little"))


def fence(spaces: bool) -> None:
    """Fence this process (a child, before any strategy code runs; ``spaces``: it is the
    first of its own PID, mount, network and IPC namespaces): a ``/proc`` of its own PID
    namespace, a small ``/tmp`` of its own (``MAX_TMP_BYTES``, gone with it) and every other
    folder others may write to covered, an unprivileged user (as root), a user namespace of
    its own (no capability left), no new privileges, and memory no other process may
    read."""
    if spaces:
        _libc.mount(None, b"/", None, _MS_REC | _MS_PRIVATE, None)
        _libc.mount(b"proc", b"/proc", b"proc", _MS_NOSUID | _MS_NODEV | _MS_NOEXEC, None)
        _own_tmp()
    if os.geteuid() == 0:
        os.setgroups([])
        os.setresgid(NOBODY, NOBODY, NOBODY)
        os.setresuid(NOBODY, NOBODY, NOBODY)
    _call("unshare", _CLONE_NEWUSER)
    _libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0)
    _libc.prctl(_PR_SET_DUMPABLE, 0, 0, 0, 0)


def _own_tmp() -> None:
    """Mount a fresh ``/tmp`` of this mount namespace's own (what it must still read of the
    one it covers, ``_KEEP``, bound again, read-only), and cover with an empty read-only one
    each folder of ``SHARED_PLACES`` that other users may write to. A mount that fails ends
    the child: it must not play with a ``/tmp`` other matches share."""
    cwd = os.getcwd()
    shared = os.open("/tmp", getattr(os, "O_PATH", 0o10000000) | os.O_DIRECTORY)
    try:
        _mount(b"tmpfs", "/tmp", b"tmpfs", _MS_NOSUID | _MS_NODEV,
               f"size={MAX_TMP_BYTES},nr_inodes={MAX_TMP_FILES},mode=1777")
        for path in _KEEP:
            source = f"/proc/self/fd/{shared}/{os.path.relpath(path, '/tmp')}"
            if not os.path.exists(source):
                continue
            if os.path.isdir(source):
                os.makedirs(path, 0o755, exist_ok=True)
            else:
                os.makedirs(os.path.dirname(path), 0o755, exist_ok=True)
                os.close(os.open(path, os.O_CREAT | os.O_WRONLY, 0o644))
            _mount(source.encode(), path, None, _MS_BIND | _MS_REC)
            _mount(None, path, None, _MS_REMOUNT | _MS_BIND | _MS_RDONLY)
    finally:
        os.close(shared)
    for place in SHARED_PLACES:
        try:
            open_to_others = os.path.isdir(place) and os.stat(place).st_mode & 0o022
        except OSError:
            open_to_others = False
        if open_to_others:
            _mount(b"tmpfs", place, b"tmpfs", _MS_NOSUID | _MS_NODEV | _MS_NOEXEC | _MS_RDONLY,
                   "size=4k,nr_inodes=2,mode=0755")
    if cwd == "/tmp" or cwd.startswith("/tmp/"):
        # The old working directory lies in the covered /tmp, which ".." would lead back to.
        os.makedirs(cwd, 0o755, exist_ok=True)
        os.chdir(cwd)


def _mount(source: bytes | None, target: str, kind: bytes | None, flags: int,
           options: str | None = None) -> None:
    """mount(2), or SandboxError."""
    if _libc.mount(source, target.encode(), kind, flags,
                   options.encode() if options else None) != 0:
        raise SandboxError(f"could not mount {target} in the child: "
                           f"{os.strerror(ctypes.get_errno())}")


def limit(memory_limit: int | None, cpu_limit: float | None) -> None:
    """Resource limits of this process and what it starts: processes, file size, open
    files, no core dumps, CPU seconds (the match's thinking budget) and memory."""
    limits = {resource.RLIMIT_NPROC: MAX_PROCESSES, resource.RLIMIT_FSIZE: MAX_FILE_BYTES,
              resource.RLIMIT_NOFILE: MAX_OPEN_FILES, resource.RLIMIT_CORE: 0}
    if cpu_limit:
        limits[resource.RLIMIT_CPU] = max(1, int(cpu_limit + 1))
    if memory_limit:
        with open("/proc/self/statm") as f:
            held = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        limits[resource.RLIMIT_AS] = held + (int(memory_limit) << 20)
    for kind, value in limits.items():
        with suppress(ValueError, OSError):
            resource.setrlimit(kind, (value, value))
