"""A plugin for the flood test: a defender granted the oracle that asks the engine for the
enemy's script over and over from a thread, reads none of the answers, and sleeps."""

from __future__ import annotations

import gc
import threading
import time
from multiprocessing.connection import Connection

from tournament import Strategy, Team, hookimpl


class Flood(Strategy):
    """Floods the oracle with requests it never reads the answers of, then sleeps."""

    name = "flood"
    teams = (Team.DEFENDER,)

    def step(self, obs):
        """On its second step: the flood, then a sleep past any limit."""
        if obs.step == 1:
            conns = [o for o in gc.get_objects() if isinstance(o, Connection) and not o.closed]

            def flood() -> None:
                for _ in range(100_000):
                    for conn in conns:
                        conn.send_bytes(b"O500")

            threading.Thread(target=flood, daemon=True).start()
            time.sleep(10**6)
        return obs.own


@hookimpl
def register_strategies(register):
    register(Flood)
