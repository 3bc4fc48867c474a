"""A one-file plugin for the output's review tests: strategies whose figures and faults carry
text that breaks pages or sums, and an arena whose own name and description are hostile."""

from __future__ import annotations

import dataclasses
from importlib.resources import files

from tournament import Decision, Observation, Strategy, Team, hookimpl
from tournament.game.arena_file import arena_from_text

MARKUP = "<!--<script>"
"""Opens an HTML comment and a script: inside a page's script element, the parser then runs
past the element's real end (everything after it on the page becomes its text)."""

ESCAPE = "\x1b]0;owned\x07\x1b[2J"
"""A terminal's title set and its screen cleared."""


class Markup(Strategy):
    """Defender that stays, with ``MARKUP`` in its figures; from step ``fail`` (0: never) it
    raises an exception whose message is ``MARKUP``."""

    name = "test-markup"
    teams = (Team.DEFENDER,)

    def __init__(self, fail: int = 0) -> None:
        self.fail = fail

    def step(self, obs: Observation):
        if self.fail and obs.step + 1 >= self.fail:
            raise RuntimeError(MARKUP)
        return Decision(obs.own, {"note": MARKUP, MARKUP: 1})


class Boaster(Strategy):
    """Defender that stays and claims LP times near the largest float (finite numbers, whose
    sum is not)."""

    name = "test-boaster"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        return Decision(obs.own, {"build_s": 1.7e308, "solve_s": 1.7e308, "variables": 1.7e308})


@hookimpl
def register_strategies(register):
    register(Markup)
    register(Boaster)


@hookimpl
def register_arenas(register):
    small = arena_from_text((files("arenas") / "small.toml").read_text(encoding="utf-8"),
                            source="small.toml", default_name="small")
    register(dataclasses.replace(small, name=f"$\\foo$ {MARKUP} {ESCAPE}",
                                 description=f"odd {ESCAPE}", source=f"here {ESCAPE}"),
             name="test-odd-arena")
    odd = type(ESCAPE, (), {})()  # a class whose name is escape codes, in an arena's field
    register(dataclasses.replace(small, obstacles=(odd,)), name="test-bad-arena")
