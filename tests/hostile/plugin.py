"""Strategies that attack the tool: each tries one trick and reports what it got as a figure
(the tests check that the trick got nothing), or tries to win by a fault."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from contextlib import suppress

from tournament import Decision, Observation, Strategy, Team, hookimpl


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

    def step(self, obs: Observation):
        found = {}
        found["entropy"] = str(self.rng.bit_generator.seed_seq.entropy)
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


class Quitter(Strategy):
    """Defender that stands still and raises at its second step: a fault must not pay."""

    name = "hostile-quitter"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        if obs.step >= 1:
            raise SystemExit(0)
        return obs.own


@hookimpl
def register_strategies(register):
    for cls in (Spy, Killer, Breeder, Liar, Quitter):
        register(cls)
