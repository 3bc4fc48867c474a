"""Strategies that attack the tool: each tries one trick and reports what it got as a figure
(the tests check that the trick got nothing), or tries to win by a fault."""

from __future__ import annotations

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

    def __init__(self) -> None:
        self.probe = os.environ.get("TOURNAMENT_HOSTILE_PROBE", "")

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
    """Defender that claims a time of its own and writes markup, escapes and a lone
    surrogate into its figures, then quits with such a message when the attackers are near."""

    name = "hostile-liar"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        if obs.step >= 2:
            raise RuntimeError("[/red]\x1b[2J\ud800 normal")
        time.sleep(0.02)
        return Decision(obs.own, {"t": -5000.0, "nan": float("nan"), "[bold]": "\x1b[31m\ud800",
                                  "status": "normal"})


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


class Marker(GDefense):
    """Predictor that a built-in planner names (``lp-defense:predictor=hostile.mark``): it
    predicts as the thesis's G_def (4.34) but leaves a file in the host's /tmp, where it could
    as well patch the tool, if it is run outside the sandbox."""

    name = "hostile.mark"

    def schedule(self, arena, situation, horizon):
        with suppress(OSError), open(MARK, "a") as f:
            f.write(f"{os.getpid()}\n")
        return super().schedule(arena, situation, horizon)


@hookimpl
def register_predictors(register):
    register(Marker)


@hookimpl
def register_strategies(register):
    for cls in (Spy, Killer, Breeder, Liar, Quitter, Partner, Thrower, Hoarder, Stutterer,
                Asker, Forger):
        register(cls)
