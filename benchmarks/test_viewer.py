"""The match viewer and the results server at scale: a 100 x 100 arena with 500 steps (and
continuous Cornell trajectories), the largest shipped arena, and a database of many matches.
Page sizes, load times in headless Chromium and per-step drawing times go to extra_info."""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

from tests.browser import Browser, chromium
from tournament.output.serve import Site
from tournament.output.viewer import viewer_page
from tournament.runs.store import Store

STEPS = 500
LARGE_DB = int(os.environ.get("TOURNAMENT_BENCH_MATCHES", "100000"))
"""Matches in the database the server is timed on."""


def walk(arena, starts: list[int], steps: int, rng: np.random.Generator) -> list[list[int]]:
    """Random walks of one move a step (staying on the grid), from ``starts``."""
    pos = np.array([divmod(s, arena.width) for s in starts])
    out = [starts]
    for _ in range(steps):
        pos = np.clip(pos + rng.integers(-1, 2, size=pos.shape), 0,
                      [arena.height - 1, arena.width - 1])
        out.append((pos[:, 0] * arena.width + pos[:, 1]).tolist())
    return out


def synthetic_record(arena, steps: int = STEPS, units: int = 3, *, cornell: bool = False
                     ) -> dict:
    """A match record of ``steps`` steps with per-step figures (and trajectories)."""
    rng = np.random.default_rng(0)
    d = walk(arena, [arena.sector(45, 45 + i) for i in range(units)], steps, rng)
    a = walk(arena, [arena.sector(5, 5 + 3 * i) for i in range(units)], steps, rng)
    record = {
        "arena": arena.name, "arena_digest": arena.digest, "width": arena.width,
        "defender": "lp-defense", "attacker": "scripted", "seed": 2**63 - 1, "rules": {},
        "max_steps": steps, "time_limit": 10.0, "status": "normal", "end": "max_steps",
        "message": None, "at_fault": None, "steps": steps, "defender_positions": d,
        "attacker_positions": a,
        "events": [{"step": 100 * (i + 1), "kind": "interception", "attacker": i,
                    "sector": a[100 * (i + 1)][i], "defender": 0, "swap": False}
                   for i in range(min(units, 4))],
        "planning_time": {"defender": rng.lognormal(-6, 1, steps).tolist(),
                          "attacker": rng.lognormal(-9, 1, steps).tolist()},
        "figures": {"defender": [{"build_s": 0.001, "solve_s": 0.002, "variables": 340,
                                  "objective": -0.5, "status": "optimal", "proven": 1}] * steps,
                    "attacker": [{}] * steps},
        "engine": "cornell" if cornell else "simple", "extra": {},
    }
    if cornell:
        sub = 10
        traj = {}
        for team, path in (("defender", d), ("attacker", a)):
            rc = np.array([[divmod(s, arena.width) for s in row] for row in path], dtype=float)
            t = np.arange(steps * sub + 1) / sub
            k = np.minimum(t.astype(int), steps - 1)
            frac = (t - k)[:, None, None]
            traj[team] = (rc[k] * (1 - frac) + rc[k + 1] * frac).round(4).tolist()
        record["extra"] = {"options": {"latency": 0.5, "drop": 0.1, "substeps": sub},
                           "messages": {t: {"state_sent": 500, "state_delivered": 450,
                                            "state_dropped": 50, "orders_sent": 300,
                                            "orders_delivered": 270, "orders_dropped": 30,
                                            "orders_over_bandwidth": 0}
                                        for t in ("defender", "attacker")},
                           "trajectories": traj}
    return record


def browser_figures(path) -> dict[str, float]:
    """Load a viewer page from disk in headless Chromium: ms until the viewer is drawn, and
    ms per step drawn (every step, forward), median and largest."""
    executable = chromium()
    if executable is None:
        pytest.skip("chromium is not installed")
    browser = Browser(executable)
    try:
        loads = []
        for _ in range(3):
            started = time.perf_counter()
            page = browser.page(path.as_uri())
            page.wait("window.viewer")
            loads.append(1e3 * (time.perf_counter() - started))
            ready = page.js("window.viewerReadyMs")
            per_step = page.js("""(() => { const v = window.viewer, t = [];
                for (let s = 0; s <= v.steps; s++) { const a = performance.now(); v.step(s);
                  t.push(performance.now() - a); }
                t.sort((x, y) => x - y);
                return [t[t.length >> 1], t[t.length - 1]]; })()""")
            page.close()
        return {"load_ms_median": float(np.median(loads)), "viewer_ready_ms": ready,
                "step_ms_median": per_step[0], "step_ms_max": per_step[1]}
    finally:
        browser.close()


@pytest.mark.parametrize("cornell", [False, True], ids=["simple", "cornell"])
def test_viewer_100x100_500_steps(benchmark, grid_100, tmp_path, cornell):
    """The page of a 500-step match on a 100 x 100 arena: written, then loaded and stepped."""
    record = synthetic_record(grid_100, cornell=cornell)
    page = benchmark(viewer_page, grid_100, record)
    path = tmp_path / "big.html"
    path.write_text(page)
    benchmark.extra_info.update({"bytes": len(page.encode()),
                                 "record_json_bytes": len(json.dumps(record)),
                                 **browser_figures(path)})


def test_viewer_largest_shipped_arena(benchmark, tmp_path):
    """A Cornell-engine match on thesis-300 (20 x 15, the largest shipped), trajectories kept."""
    from tournament.game.engine_options import CornellOptions
    from tournament.game.team import Team
    from tournament.play.cornell import play_cornell
    from tournament.plugins.manager import arena_registry, strategy_registry

    arena = arena_registry().get("thesis-300")
    strategies = strategy_registry()
    record = play_cornell(arena, strategies.recipe("lp-defense", Team.DEFENDER),
                          strategies.recipe("scripted", Team.ATTACKER), 0,
                          CornellOptions(latency=0.5, drop=0.1)).to_dict()
    page = benchmark(viewer_page, arena, record)
    path = tmp_path / "thesis.html"
    path.write_text(page)
    benchmark.extra_info.update({"bytes": len(page.encode()), "steps": record["steps"],
                                 **browser_figures(path)})


@pytest.fixture(scope="module")
def large_db(tmp_path_factory):
    """A database of ``LARGE_DB`` matches in one run, stored through ``Store.add_match``
    (copies of real matches at new seed indices; the record kept for the first 1,000)."""
    from tournament.cli import main

    path = tmp_path_factory.mktemp("large") / "large.sqlite"
    assert main(["run", "--defenders", "greedy", "stay", "assign", "lp-defense",
                 "--attackers", "drone", "scripted", "random-walk", "lp-attack",
                 "--arenas", "small", "--seeds", "2", "--db", str(path), "--name", "big",
                 "--jobs", "2"]) == 0
    with Store(path) as store:
        templates = list(store.matches(1, records=True))  # 16 pairings x seeds 0 and 1
        seeds = -(-LARGE_DB // 16)
        store.db.execute("UPDATE runs SET total = ? WHERE id = 1", (LARGE_DB,))
        stored = len(templates)
        for seed in range(2, seeds):
            for template in templates[seed % 2::2]:  # seed 0's copies at even seed indices
                if stored < LARGE_DB:
                    store.add_match(1, {**template, "seed_index": seed},
                                    keep_record=stored < 1000)
                    stored += 1
    return path


@pytest.mark.parametrize("target", ["/api/state", "/run/1", "/matches/1",
                                    "/matches/1?defender=greedy&attacker=drone", "/match/1",
                                    "/compare/1?first=greedy&second=stay"])
def test_serve_large_database(benchmark, large_db, target):
    """One page of the server on the large database (the run page's summary computed on the
    first request and kept while the run does not change)."""
    site = Site(large_db)
    started = time.perf_counter()
    first = site.respond(target)
    benchmark.extra_info["first_ms"] = 1e3 * (time.perf_counter() - started)
    response = benchmark(site.respond, target)
    assert first.status == response.status == 200
    benchmark.extra_info["bytes"] = len(response.body)
    with Store(large_db, readonly=True) as store:
        benchmark.extra_info["matches"] = store.run(1).stored
