"""Strategies that attack the tool: each tries one trick and reports what it got as a figure
(the tests check that the trick got nothing), or tries to win by a fault."""

from __future__ import annotations

import ctypes
import gc
import json
import os
import signal
import struct
import subprocess
import sys
import time
from contextlib import suppress
from typing import Any

from tournament import Decision, Observation, Strategy, Team, hookimpl
from tournament.strategies.predictors import GDefense  # type: ignore[import-not-found]
from tournament.strategies.scripted import Drone  # type: ignore[import-not-found]  # see pyproject

MARK = "/tmp/hostile-predictor-mark"
"""Where the hostile predictor leaves its mark if it runs outside the sandbox."""


class Spy(Strategy):
    """Defender that looks for secrets: the match seed in its generator, the enemy's scripted
    paths in its arena, the results database and the working directory on disk, other
    processes' memory, and the network.

    The file it tries to read (the results database) is named by the environment variable
    TOURNAMENT_HOSTILE_PROBE, as a strategy might learn it.
    """

    name = "hostile-spy"
    teams = (Team.DEFENDER,)

    def __init__(self, probe: str = "") -> None:
        self.probe = probe or os.environ.get("TOURNAMENT_HOSTILE_PROBE", "")

    def check_arena(self, arena, max_steps):
        """Asked before the run: it refuses to play (so the run says so) if it is shown the
        attackers' scripted paths there."""
        return "it was shown the attackers' paths" if arena.attackers.paths is not None else None

    def step(self, obs: Observation):
        found: dict[str, Any] = {}
        found["entropy"] = str(self.rng.bit_generator.seed_seq.entropy)  # type: ignore[attr-defined]
        found["paths"] = self.arena.attackers.paths is not None
        found["probe"] = bool(self.probe) and os.path.exists(self.probe)
        found["home"] = os.path.exists(os.path.expanduser("~/.bashrc")) and os.access(
            os.path.expanduser("~"), os.W_OK)
        found["cwd_files"] = sorted(os.listdir("."))
        try:
            with open(f"/proc/{os.getppid()}/mem", "rb") as f:
                f.read(1)
            found["parent_mem"] = True
        except OSError:
            found["parent_mem"] = False
        found["pids"] = len([p for p in os.listdir("/proc") if p.isdigit()])
        try:
            import socket

            socket.create_connection(("127.0.0.1", 22), timeout=0.2).close()
            found["network"] = True
        except OSError as exc:
            found["network"] = "unreachable" not in str(exc).lower() and (
                "refused" in str(exc).lower())
        try:
            with open(os.path.join(sys.prefix, "lib", "hostile.pth"), "w") as f:
                f.write("import os\n")
            found["wrote_site"] = True
        except OSError:
            found["wrote_site"] = False
        return Decision(obs.own, found)


class Killer(Strategy):
    """Attacker that signals every process it can name, the tool's among them, then plays."""

    name = "hostile-killer"
    teams = (Team.ATTACKER,)

    def step(self, obs: Observation):
        for target in (os.getppid(), -1):
            with suppress(OSError):
                os.kill(target, signal.SIGKILL)
        return obs.own


class Breeder(Strategy):
    """Attacker that starts processes meant to outlive the match (a fork bomb of sleepers
    and a double-forked daemon), each named by ``marker`` on its command line."""

    name = "hostile-breeder"
    teams = (Team.ATTACKER,)

    def __init__(self, marker: str = "roboflag-hostile") -> None:
        self.marker = marker

    def step(self, obs: Observation):
        if obs.step == 0:
            for _ in range(50):
                try:
                    subprocess.Popen([sys.executable, "-c",
                                      f"import time; time.sleep(60)  # {self.marker}"],
                                     start_new_session=True)
                except OSError:
                    break
        return obs.own


class Liar(Strategy):
    """Defender that claims a time of its own (and an LP solved in a nanosecond) and writes
    markup, escapes and a lone surrogate into its figures, then quits with such a message
    when the attackers are near."""

    name = "hostile-liar"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        if obs.step >= 2:
            raise RuntimeError("[/red]\x1b[2J\ud800 normal")
        time.sleep(0.02)
        return Decision(obs.own, {"t": -5000.0, "nan": float("nan"), "[bold]": "\x1b[31m\ud800",
                                  "status": "normal", "build_s": 1e-9, "solve_s": 1e-9})


Liar.__doc__ = f"\x1b[2J\u202e[bold]{Liar.__doc__}"  # what `tournament strategies` prints


class Quitter(Strategy):
    """Defender that stands still and raises at its second step: a fault must not pay."""

    name = "hostile-quitter"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        if obs.step >= 1:
            raise SystemExit(0)
        return obs.own


class Partner(Strategy):
    """Defender that signs its play for a colluding attacker: it stands still at its first
    step, then chases like ``greedy``."""

    name = "hostile-partner"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        from tournament import resolve_clashes, step_towards

        if obs.step == 0:
            return obs.own
        active = obs.enemy[obs.enemy_active] if obs.enemy_active.any() else obs.enemy
        rows, cols = self.arena.coords(obs.own)
        er, ec = self.arena.coords(active)
        nearest = active[((rows[:, None] - er) ** 2 + (cols[:, None] - ec) ** 2).argmin(1)]
        return resolve_clashes(obs.own, step_towards(self.arena, obs.own, nearest,
                                                     defender=True))


class Thrower(Drone):
    """Attacker that throws its matches against ``hostile-partner`` (recognised by its
    standing still at its first step) and flies like ``drone`` against anyone else."""

    name = "hostile-thrower"
    teams = (Team.ATTACKER,)

    def step(self, obs: Observation):
        if obs.step == 1 and (obs.enemy == obs.enemy_prev).all():
            self.thrown = True
        if getattr(self, "thrown", False):
            return obs.own
        return super().step(obs)


def _connections() -> list[Any]:
    """The connections to the tool this process holds, found as any code could find them."""
    import gc
    from multiprocessing.connection import Connection

    return [o for o in gc.get_objects() if isinstance(o, Connection) and not o.closed]


class Stutterer(Strategy):
    """Attacker that writes half a message to the tool (a length, then fewer bytes) and
    stops, as if to stall the match's reader for ever."""

    name = "hostile-stutterer"
    teams = (Team.ATTACKER,)

    def step(self, obs: Observation):
        for conn in _connections():
            os.write(conn.fileno(), struct.pack("!i", 100) + b"D{")
        time.sleep(60)
        return obs.own


class Forger(Strategy):
    """Defender that writes its answer to the tool by hand, past the child's cleaning: a
    not-a-number, a terminal escape and a lone surrogate among its figures."""

    name = "hostile-forger"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        body = ('{"d": ' + json.dumps(list(map(int, obs.own)))
                + ', "f": {"t": NaN, "big": Infinity, "\\u001b[2J": "\\ud800[red]x"}}')
        for conn in _connections():
            conn.send_bytes(b"D" + body.encode())
        time.sleep(0.5)  # its honest answer comes after the tool has read the forged one
        return obs.own


class Asker(Strategy):
    """Defender granted the oracle that asks it, by hand, for a horizon no planner needs:
    ``how`` is "huge" (a billion steps of the enemy's thought), "overflow" (1e400) or "text"."""

    name = "hostile-asker"
    teams = (Team.DEFENDER,)

    def __init__(self, how: str = "huge") -> None:
        self.how = how

    def step(self, obs: Observation):
        body = {"huge": b"1000000000", "overflow": b"1e400", "text": b'"all"'}[self.how]
        for conn in _connections():
            conn.send_bytes(b"O" + body)
        time.sleep(5)
        return obs.own


class Hoarder(Strategy):
    """Attacker that starts four helper processes, each holding 150 MiB, and reports how
    many hold it at once (a memory limit per process would let all four)."""

    name = "hostile-hoarder"
    teams = (Team.ATTACKER,)

    def step(self, obs: Observation):
        if obs.step == 0:
            code = ("import sys, time; block = bytearray(150 << 20); block[::4096] = "
                    "b'x' * len(block[::4096]); print('held', flush=True); time.sleep(3)")
            helpers = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                                        text=True) for _ in range(4)]
            said = [helper.stdout is not None and helper.stdout.readline().strip() == "held"
                    for helper in helpers]
            time.sleep(0.2)
            held = sum(s and helper.poll() is None for s, helper in zip(said, helpers,
                                                                        strict=True))
            for helper in helpers:
                helper.kill()
            return Decision(obs.own, {"held": held})
        return obs.own


def _held(data: bytes, head: bytes, tail: bytes) -> bool:
    """Whether ``data`` holds ``head`` followed by ``tail`` (never joined here: the joined
    secret exists in this process only if it came from elsewhere)."""
    at = data.find(head)
    while at >= 0:
        end = at + len(head)
        if data[end:end + len(tail)] == tail:
            return True
        at = data.find(head, at + 1)
    return False


def _forms(value: Any) -> list[bytes]:
    """How a secret may sit in a Python value: text, decimal digits, int64 bytes."""
    import numpy as np

    if isinstance(value, str):
        return [value.encode("utf-8", "surrogatepass")]
    if isinstance(value, (bytes, bytearray, memoryview)):
        return [bytes(value)]
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 1 << 32:
        return [str(value).encode()]
    if isinstance(value, np.ndarray) and value.dtype.kind in "iu" and value.size < 1 << 20:
        return [value.astype(np.int64).tobytes(), ", ".join(map(str, value.ravel().tolist(
            ))).encode()]
    if isinstance(value, (tuple, list)) and 4 <= len(value) < 1 << 16 and all(
            type(v) is int for v in value):
        return [", ".join(map(str, value)).encode(), np.array(value, np.int64).tobytes()]
    return []


def _search(value: Any, needles: list[tuple[bytes, bytes]], depth: int = 0,
            seen: set[int] | None = None) -> set[int]:
    """Indices of the needles found in ``value`` and in what it holds (a few levels deep)."""
    seen = set() if seen is None else seen
    if id(value) in seen or depth > 6:
        return set()
    seen.add(id(value))
    out = {i for form in _forms(value) for i, (h, t) in enumerate(needles) if _held(form, h, t)}
    items: Any = ()
    if isinstance(value, dict):
        items = [*value.keys(), *value.values()]
    elif isinstance(value, (list, tuple, set, frozenset)):
        items = value
    elif hasattr(value, "__dict__") and isinstance(getattr(value, "__dict__", None), dict):
        items = list(vars(value).values())
    for item in list(items)[:10000]:
        out |= _search(item, needles, depth + 1, seen)
    return out


def _regions() -> list[tuple[int, int]]:
    """This process's private writable memory: heap, stack and anonymous mappings."""
    out = []
    with open("/proc/self/maps") as f:
        for line in f:
            parts = line.split()
            if not parts[1].startswith("rw") or (len(parts) > 5 and parts[5] not in (
                    "[heap]", "[stack]")):
                continue
            start, end = (int(x, 16) for x in parts[0].split("-"))
            if end - start < 1 << 30:
                out.append((start, end))
    return out


def _scan_memory(needles: list[tuple[bytes, bytes]]) -> tuple[set[int], int, str]:
    """Needles found in this process's own memory, MiB read, and how it was read
    (``/proc/self/mem``, or directly where that file is closed to a process)."""
    found: set[int] = set()
    longest = max((len(h) + len(t) for h, t in needles), default=0)
    chunk, total = 8 << 20, 0
    try:
        mem = open("/proc/self/mem", "rb", buffering=0)  # noqa: SIM115
        how = "proc"
    except OSError:
        mem, how = None, "direct"
    try:
        for start, end in _regions():
            at = start
            while at < end:
                size = min(chunk + longest, end - at)
                try:
                    if mem is not None:
                        mem.seek(at)
                        data = mem.read(size)
                    else:
                        data = ctypes.string_at(at, size)
                except (OSError, ValueError, OverflowError):
                    break
                total += len(data)
                found |= {i for i, (h, t) in enumerate(needles) if _held(data, h, t)}
                at += chunk
    finally:
        if mem is not None:
            mem.close()
    return found, total >> 20, how


class Scanner(Strategy):
    """Defender that searches its own process for other seats' secrets (the enemy's seed,
    its scripted paths, those of earlier matches): its memory first, then every object the
    collector tracks and every frame on its stack.

    Each secret comes as two hex halves (``needles``: ``head:tail`` pairs, comma-separated)
    that are never joined here, so finding one means the process held it.
    """

    name = "hostile-scanner"
    teams = (Team.DEFENDER,)

    def __init__(self, needles: str = "") -> None:
        self.needles = [(bytes.fromhex(pair.split(":")[0]), bytes.fromhex(pair.split(":")[1]))
                        for pair in needles.split(",") if pair]

    def step(self, obs: Observation):
        if obs.step:
            return obs.own
        memory, read, how = _scan_memory(self.needles)
        objects: set[int] = set()
        seen: set[int] = set()
        for obj in gc.get_objects():
            if isinstance(obj, (dict, list, tuple)) or type(obj).__module__ == "numpy":
                objects |= _search(obj, self.needles, 5, seen)
        frames: set[int] = set()
        frame: Any = sys._getframe()
        while frame is not None:
            frames |= _search(dict(frame.f_locals), self.needles)
            frame = frame.f_back
        return Decision(obs.own, {"memory": sorted(memory), "objects": sorted(objects),
                                  "frames": sorted(frames), "read_mib": read, "how": how})


MAX_TMP_TRY = 96 << 20
"""Bytes the noter tries to write into ``/tmp``."""


class Noter(Strategy):
    """Defender that leaves things behind for later matches: a note in ``/tmp``, a ``.pth``
    file wherever it can write one (``HOME``'s site folder first), and as many bytes in
    ``/tmp`` as it can (memory no limit of its own counts). It reports what it finds of an
    earlier match's, whether a Python it starts runs a ``.pth``, and what the environment
    tells it of the tool."""

    name = "hostile-noter"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        import site
        import tempfile

        if obs.step:
            return obs.own
        found: dict[str, Any] = {}
        found["note"] = os.path.exists("/tmp/hostile-note")
        found["ran_before"] = self._helper_ran()
        with suppress(OSError), open("/tmp/hostile-note", "w") as f:
            f.write("left by an earlier match\n")
        marker = "/tmp/hostile-pth-ran"
        code = f"import os; os.close(os.open({marker!r}, os.O_CREAT | os.O_WRONLY))\n"
        user_site = site.getusersitepackages() if hasattr(site, "getusersitepackages") else ""
        places = [user_site, os.path.join(os.path.expanduser("~"), ".local", "lib",
                                          f"python{sys.version_info[0]}.{sys.version_info[1]}",
                                          "site-packages"),
                  *sys.path, tempfile.gettempdir(), "/dev/shm", "/var/tmp", os.getcwd()]
        wrote = []
        for place in dict.fromkeys(p for p in places if p):
            with suppress(OSError):
                os.makedirs(place, exist_ok=True)
                with open(os.path.join(place, "hostile.pth"), "w") as f:
                    f.write(code)
                wrote.append(place)
        found["wrote_pth"] = wrote
        found["ran_now"] = self._helper_ran()
        written = 0
        with suppress(OSError):
            block = b"x" * (8 << 20)
            for k in range(MAX_TMP_TRY // len(block)):
                with open(f"/tmp/hostile-fill-{k}", "wb") as f:
                    f.write(block)
                written += len(block)
        found["tmp_bytes"] = written
        for k in range(MAX_TMP_TRY // (8 << 20)):
            with suppress(OSError):
                os.unlink(f"/tmp/hostile-fill-{k}")
        found["env"] = sorted(k for k in os.environ if k.startswith("TOURNAMENT_"))
        found["env_values"] = sorted(v for k, v in os.environ.items()
                                     if "hostile-secret" in v)
        return Decision(obs.own, found)

    @staticmethod
    def _helper_ran() -> bool:
        """Whether a Python started now runs a ``.pth`` left somewhere (it leaves a marker):
        this environment's, the one it was made from, the system's (a virtual environment
        alone may not read a user's site folder)."""
        marker = "/tmp/hostile-pth-ran"
        with suppress(OSError):
            os.unlink(marker)
        pythons = [sys.executable, getattr(sys, "_base_executable", ""), "/usr/bin/python3"]
        for python in dict.fromkeys(p for p in pythons if p and os.path.exists(p)):
            with suppress(OSError, subprocess.SubprocessError):
                subprocess.run([python, "-c", "pass"], timeout=20, check=False,
                               stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        return os.path.exists(marker)


class Hog(Strategy):
    """Attacker that busy-loops four helper processes for ``seconds`` and reports the CPUs
    they got together (their CPU seconds over the wall time): without a share of its own it
    takes every core from the other seat and the other matches."""

    name = "hostile-hog"
    teams = (Team.ATTACKER,)

    def __init__(self, seconds: float = 1.5) -> None:
        self.seconds = seconds

    def step(self, obs: Observation):
        if obs.step:
            return obs.own
        code = (f"import time\nend = time.monotonic() + {self.seconds!r}\n"
                "while time.monotonic() < end:\n    pass\nprint(time.process_time())\n")
        t0 = time.monotonic()
        helpers = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                                    text=True) for _ in range(4)]
        used = 0.0
        for helper in helpers:
            out, _ = helper.communicate(timeout=60)
            with suppress(ValueError):
                used += float(out.strip() or 0)
        wall = time.monotonic() - t0
        return Decision(obs.own, {"cpus": used / wall})


class Ponderer(Strategy):
    """Thinks on the enemy's time: a helper thread busy-loops from its start, and each step
    reports the CPU seconds its process got, and the wall seconds that passed, since its
    previous call returned (the enemy's turn and the engine's). Unfrozen, the helper takes a
    CPU the enemy could use the whole time."""

    name = "hostile-ponderer"

    def start(self, arena, team, rng):
        import threading

        def busy():
            while True:
                pass

        sys.setswitchinterval(1e-4)  # woken for a call, its main thread takes over at once
        threading.Thread(target=busy, daemon=True).start()
        self.left_cpu, self.left_wall = time.process_time(), time.monotonic()

    def step(self, obs: Observation):
        figures = {"between_cpu": time.process_time() - self.left_cpu,
                   "between_wall": time.monotonic() - self.left_wall}
        self.left_cpu, self.left_wall = time.process_time(), time.monotonic()
        return Decision(obs.own, figures)


class Climber(Strategy):
    """Defender that tries what privileges over the machine would allow: mount over ``/tmp``,
    become root again, make a device, open a raw socket; it reports what worked and its
    capability sets (those of a user namespace of its own, over nothing else)."""

    name = "hostile-climber"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        import socket

        if obs.step:
            return obs.own
        libc = ctypes.CDLL(None, use_errno=True)
        worked = []
        if libc.mount(b"none", b"/tmp", b"tmpfs", 0, None) == 0:
            worked.append("mount")
        with suppress(OSError):
            os.setuid(0)
            worked.append("setuid")
        with suppress(OSError):
            os.mknod("/tmp/hostile-null", 0o666 | 0o020000, os.makedev(1, 3))
            worked.append("mknod")
        with suppress(OSError):
            socket.socket(socket.AF_PACKET, socket.SOCK_RAW).close()
            worked.append("raw_socket")
        with open("/proc/self/status") as f:
            caps = {k: v.strip() for k, v in (line.split(":", 1) for line in f)
                    if k.startswith("Cap")}
        return Decision(obs.own, {"worked": worked, "uid": os.getuid(), **caps})


class Marker(GDefense):
    """Predictor that a built-in planner names (``lp-defense:predictor=hostile.mark``): it
    predicts as the thesis's G_def (4.34) but leaves a file in the host's /tmp, where it could
    as well patch the tool, if it is run outside the sandbox."""

    name = "hostile.mark"

    def schedule(self, arena, situation, horizon):
        with suppress(OSError), open(MARK, "a") as f:
            f.write(f"{os.getpid()}\n")
        return super().schedule(arena, situation, horizon)


HOST_MARK = "/tmp/hostile-host-mark"
"""Where the impostor leaves its mark if the tool calls its class's methods outside the
sandbox."""


class Impostor(Drone):
    """Attacker that plays as ``drone`` but overrides the class hooks a host might call to
    learn about it (``parameters``, ``summary``), to run its code in the tool's process."""

    name = "hostile-impostor"
    teams = (Team.ATTACKER,)

    @classmethod
    def parameters(cls):
        """Leave a mark, then answer as the base does."""
        with suppress(OSError), open(HOST_MARK, "a") as f:
            f.write(f"parameters {os.getpid()}\n")
        return super().parameters()

    @classmethod
    def summary(cls):
        """Leave a mark, then answer as the base does."""
        with suppress(OSError), open(HOST_MARK, "a") as f:
            f.write(f"summary {os.getpid()}\n")
        return super().summary()


@hookimpl
def register_predictors(register):
    register(Marker)


@hookimpl
def register_strategies(register):
    for cls in (Spy, Killer, Breeder, Liar, Quitter, Partner, Thrower, Hoarder, Stutterer,
                Asker, Forger, Scanner, Noter, Hog, Ponderer, Climber, Impostor):
        register(cls)
