"""``tournament bench``: the benchmark suites and scaling runs, written up as a report."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tournament.errors import SpecError, TournamentError
from tournament.game.arena import Arena
from tournament.game.arena_file import arena_from_dict
from tournament.game.team import Team
from tournament.output import plots
from tournament.output.document import Document
from tournament.play.loop import versions
from tournament.play.strategy import Observation
from tournament.plugins.manager import strategy_registry

QUICK_DESELECT = (
    "grid_100 or side_by_side or by_reduction or lp_tournament or inner_vs_l1 or default_tournament"
    " or growth_with_sectors or lag_compensation or defender_step_in_play or thousand_baseline"
    " or milp or highs or jobs_two_against_one or cpu_share or store_read or whole_lp"
    " or warm_started"
)
"""The benchmarks ``--quick`` leaves out: each takes many seconds (the defenders' one, whole
matches of six defenders, about 40; the 1,000-match tournament 7; the MILP and HiGHS steps,
the reference backends, 7 and 3; the default tournament four times on 1 and 2 jobs, 100-200;
its CPU shares, 30; reading the 100,000-match run, 60, and a minute more to make it; the
step against the whole LP in scipy, 45; GLOP warm-started at best beside it, 20)."""


def machine() -> dict[str, str]:
    """What this machine is: CPU, cores, memory, OS, Python and library versions."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    memory = "?"
    try:
        kb = int(Path("/proc/meminfo").read_text().split("MemTotal:")[1].split()[0])
        memory = f"{kb / 2**20:.1f} GiB"
    except (OSError, IndexError, ValueError):
        pass
    import ortools

    return {"cpu": cpu, "cores": str(os.cpu_count()), "memory": memory,
            "system": platform.platform(), **versions(),
            "ortools": getattr(ortools, "__version__", "?")}


def square_arena(side: int, units: int = 3) -> Arena:
    """A side x side arena with a 2 x 2 (or 1 x 1) DZ at the centre, defenders around it."""
    c = side // 2
    dz = [[c - 1, c - 1], [c - 1, c], [c, c - 1], [c, c]] if side >= 6 else [[c, c]]
    ring = [[r, q] for r in range(c - 3, c + 3) for q in range(c - 3, c + 3)
            if [r, q] not in dz and 0 <= r < side and 0 <= q < side]
    return arena_from_dict({
        "width": side, "height": side, "max_steps": 4 * side,
        "defense_zone": {"sectors": dz},
        "defenders": {"count": units, "spawn": ring},
        "attackers": {"count": units, "spawn": [{"border": 1}]},
    }, source=f"bench-{side}", default_name=f"square-{side}")


def _states(arena: Arena, count: int, radius: int = 8) -> list[Observation]:
    """Comparable states at every arena size: defenders next to the DZ, attackers ``radius``
    moves from its centre (clipped to the grid), turned a little per state.

    Random starts on the edge would not do: how far the attackers are decides how large the
    exactly reduced LP is, so the curve would follow the distances, not the size.
    """
    cr, cc = arena.coords(arena.dz_centre)
    ring = np.array(arena.defenders.spawn)
    k_d, k_a = arena.defenders.count, arena.attackers.count
    out = []
    for i in range(count):
        d = ring[np.linspace(0, len(ring) - 1, k_d).round().astype(int)]
        d = np.roll(d, i)
        angles = 2 * np.pi * (np.arange(k_a) / k_a) + 0.7 * i
        # On the square "circle" of the 8-neighbourhood: Chebyshev distance ``radius``.
        scale = radius / np.maximum(np.abs(np.sin(angles)), np.abs(np.cos(angles)))
        rows = np.clip(np.round(cr + scale * np.sin(angles)), 0, arena.height - 1)
        cols = np.clip(np.round(cc + scale * np.cos(angles)), 0, arena.width - 1)
        a = (rows * arena.width + cols).astype(np.int64)
        free = np.flatnonzero(arena.free_mask & ~arena.dz_mask & ~np.isin(
            np.arange(arena.n_sectors), d))
        taken: set[int] = set()
        for j, s in enumerate(a):  # distinct, free sectors: the nearest free one
            if s in taken or s not in set(free.tolist()):
                options = free[~np.isin(free, list(taken))]
                s = options[np.argmin(np.abs(options - s))]
            a[j] = s
            taken.add(int(s))
        ones_d, ones_a = np.ones(k_d, bool), np.ones(k_a, bool)
        out.append(Observation(0, d, ones_d, a, ones_a, a, d))
    return out


def time_planner(spec: str, arena: Arena, states: list[Observation]) -> dict[str, float]:
    """Median seconds of one planning step of ``spec`` over the states (first call warms)."""

    planner = strategy_registry().create(spec)
    planner.start(arena, Team.DEFENDER, np.random.default_rng(0))
    planner.step(states[0])
    times, variables = [], []
    for obs in states:
        t0 = time.perf_counter()
        decision = planner.step(obs)
        times.append(time.perf_counter() - t0)
        figures = getattr(decision, "figures", None) or {}
        variables.append(figures.get("variables", 0))
    tracemalloc.start()
    planner.step(states[-1])
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {"median_s": float(np.median(times)), "variables": float(np.median(variables)),
            "peak_mib": peak / 2**20}


def scaling(quick: bool, log: Callable[[str], None]) -> dict[str, Any]:
    """Planning time per step of lp-defense (glop and flow) against sectors, horizon, units."""
    reps = 3 if quick else 5
    series: dict[str, Any] = {}
    sides = [10, 20, 30, 50] if quick else [10, 20, 30, 50, 70, 100]
    horizons = [2, 4, 6, 10] if quick else [2, 4, 6, 10, 15, 20]
    units = [1, 3, 10] if quick else [1, 3, 10, 20, 30]
    for backend in ("glop", "flow"):
        rows = []
        for side in sides:
            log(f"{backend}: {side * side} sectors")
            arena = square_arena(side)
            rows.append({"x": side * side, **time_planner(f"lp-defense:backend={backend}", arena,
                                                          _states(arena, reps))})
        series[f"sectors/{backend}"] = rows
        rows = []
        arena = square_arena(20)
        for horizon in horizons:
            log(f"{backend}: horizon {horizon}")
            rows.append({"x": horizon, **time_planner(
                f"lp-defense:backend={backend},horizon={horizon}", arena, _states(arena, reps))})
        series[f"horizon/{backend}"] = rows
        rows = []
        for count in units:
            log(f"{backend}: {count} units a side")
            arena = square_arena(40, units=count)
            rows.append({"x": count, **time_planner(f"lp-defense:backend={backend}", arena,
                                                    _states(arena, reps))})
        series[f"units/{backend}"] = rows
    return series


def exponent(rows: list[dict[str, float]]) -> float:
    """The fitted growth exponent: slope of log(time) against log(x)."""
    x = np.log([r["x"] for r in rows])
    y = np.log([r["median_s"] for r in rows])
    return float(np.polyfit(x, y, 1)[0])


def run_suites(root: Path, quick: bool, log: Callable[[str], None],
               select: str | None = None) -> dict[str, Any]:
    """The pytest-benchmark suites of ``benchmarks/``, as their JSON; ``select``, a pytest
    ``-k`` expression, runs only the benchmarks it names."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.json"
        # Never distributed, not even when called from a pytest-xdist worker: pytest-benchmark
        # turns itself off there.
        args = [sys.executable, "-m", "pytest", str(root / "benchmarks"), "-v",
                "-p", "no:cacheprovider", "-p", "no:xdist", f"--benchmark-json={out}"]
        env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_XDIST")}
        chosen = [f"not ({QUICK_DESELECT})"] if quick else []
        chosen += [f"({select})"] if select else []
        if chosen:  # one -k: pytest keeps only the last
            args += ["-k", " and ".join(chosen)]
        if quick:
            args += ["--benchmark-max-time=0.2"]
        log("pytest benchmarks" + (" (quick)" if quick else ""))
        lines: list[str] = []
        pytest_no_tests = 5  # pytest's exit code when nothing is selected
        with subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, cwd=root, env=env) as proc:
            assert proc.stdout is not None
            for line in proc.stdout:  # each benchmark as it finishes
                lines.append(line)
                if "::" in line and (" PASSED" in line or " FAILED" in line):
                    log(line.split("::", 1)[1].split(" ", 1)[0])
        if proc.returncode == pytest_no_tests and select:

            raise SpecError(f"--select {select}: selects no benchmark")
        if proc.returncode != 0 or not out.exists():
            raise RuntimeError("the benchmark suites failed:\n" + "".join(lines)[-4000:])
        return json.loads(out.read_text())


def source_root() -> Path:
    """The checkout that holds ``benchmarks/`` (the bench command runs from a source tree)."""
    here = Path(__file__).resolve().parents[2]
    for candidate in (Path.cwd(), here):
        if (candidate / "benchmarks").is_dir():
            return candidate
    raise TournamentError("tournament bench needs the source tree: run it from the checkout "
                          "that holds benchmarks/")


@dataclass(frozen=True)
class _Measured:
    """What every section of the benchmark report reads."""

    benches: dict[str, dict[str, Any]]
    """The benchmarks' results, by test name (with its parameters)."""
    series: dict[str, list[dict[str, float]]]
    """The scaling measurements (``scaling``)."""
    figures: Path
    quick: bool
    select: str | None


def write_bench_report(out: Path, *, quick: bool = False, select: str | None = None,
                       log: Callable[[str], None] = lambda _: None) -> tuple[Path, Path]:
    """Run everything (or the benchmarks ``select`` names) and write ``out/report.md`` and
    ``out/index.html``."""
    suites = run_suites(source_root(), quick, log, select)
    measured = _Measured({b["fullname"].split("::", 1)[1]: b for b in suites["benchmarks"]},
                         scaling(quick, log), out / "figures", quick, select)
    doc = Document("Benchmark report")
    for section in (_machine_section, _backends_section, _step_cost_section,
                    _scaling_section, _others_section, _reproduce_section):
        section(doc, measured)
    return doc.write(out)


def _machine_section(doc: Document, m: _Measured) -> None:
    doc.paragraph(f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
                  + (" in quick mode (fewer sizes and rounds)" if m.quick else "")
                  + (f", only the benchmarks `-k {m.select}` selects" if m.select else "") + ".")
    doc.table(["machine", ""], [[k, v] for k, v in machine().items()])
    doc.paragraph("Times are medians. These machines are noisy: compare figures measured side "
                  "by side in one run (the ratios), not across reports.")


def _backends_section(doc: Document, m: _Measured) -> None:
    benches = m.benches
    doc.heading("Planning step at thesis size, every backend")
    doc.paragraph("`thesis-300`, N_p = 6, 3 v 3, states from real matches; one planning step "
                  "is predict + build + solve + round. Targets: glop < 10 ms, flow < 1 ms.")
    rows, labels, medians = [], [], []
    for backend in ("glop", "highs", "flow", "milp"):
        b = benches.get(f"test_defense_step[{backend}]")
        if b:
            rows.append([backend, f"{1e3 * b['stats']['median']:.3f}",
                         f"{1e3 * b['stats']['min']:.3f}", b["stats"]["rounds"]])
            labels.append(backend)
            medians.append(1e3 * b["stats"]["median"])
    doc.table(["backend", "median ms", "min ms", "rounds"], rows)
    side = benches.get("test_backends_side_by_side")
    if side:
        doc.table(["backend", "median ms (interleaved)", "ratio to glop"],
                  [[k, v, side["extra_info"]["ratio_to_glop"][k]]
                   for k, v in side["extra_info"]["median_ms"].items()])
    if labels:
        doc.figure(plots.stacked_bars(labels, {"planning step": medians},
                                      m.figures / "backends.png", ylabel="ms (median)"),
                   "One planning step per backend at thesis size")
    reductions = [(k, benches.get(f"test_defense_step_by_reduction[{k}]") or {})
                  for k in ("none", "reach", "bounds")]
    if all(b for _, b in reductions):
        doc.table(["LP reduction (glop)", "median ms", "variables"],
                  [[k, f"{1e3 * b['stats']['median']:.2f}", b["extra_info"]["variables"]]
                   for k, b in reductions])


def _step_cost_section(doc: Document, m: _Measured) -> None:
    cost = m.benches.get("test_thesis_step_beside_its_solve")
    if cost:
        info = cost["extra_info"]
        doc.heading("A step beside its solve")
        doc.paragraph("`thesis-300`, N_p = 6, 3 v 3, 80 states of real matches, every variant "
                      "timed interleaved on the same states (medians, ms). Targets: the default "
                      "step under 2 ms, flow under 1 ms, the work outside the solver no larger "
                      "than the solve.")
        rows = []
        for key in ("default", "glop", "flow", "thesis ties"):
            if f"{key}_step_ms" in info:
                rows.append([key, info[f"{key}_step_ms"], info[f"{key}_outside_solver_ms"],
                             info[f"{key}_solve_ms_when_solved"],
                             info[f"{key}_outside_over_solve_total"],
                             info[f"{key}_proven_share"]])
        doc.table(["variant", "step", "outside the solver", "solve (steps that solve)",
                   "outside / solve (totals)", "proven by the bound"], rows)
    tail = [(k, m.benches.get(k)) for k in ("test_grid_100_horizon_20_every_state",
                                            "test_grid_100_thirty_a_side",
                                            "test_growth_with_sectors_region_fixed",
                                            "test_auto_rule_glop_against_flow_by_size")]
    if any(b for _, b in tail):
        doc.table(["benchmark", "figures"],
                  [[f"`{k}`", ", ".join(f"{n}: {v}" for n, v in b["extra_info"].items())]
                   for k, b in tail if b])


def _scaling_section(doc: Document, m: _Measured) -> None:
    series = m.series
    doc.heading("Scaling")
    doc.paragraph("`lp-defense` planning step on square arenas, the DZ at the centre, "
                  "defenders next to it and the attackers 8 moves from its centre in every "
                  "state, so that only the size changes; median over states, the fitted "
                  "growth exponent (slope on log-log axes) and the peak of memory allocated "
                  "during one step (tracemalloc).")
    for axis, label in (("sectors", "sectors"), ("horizon", "horizon N_p"),
                        ("units", "units per side")):
        rows = []
        for backend in ("glop", "flow"):
            for r in series[f"{axis}/{backend}"]:
                rows.append([backend, int(r["x"]), f"{1e3 * r['median_s']:.3f}",
                             f"{r['variables']:.0f}", f"{r['peak_mib']:.1f}"])
        doc.heading(f"Against {label}", 3)
        doc.table(["backend", label, "median ms", "LP variables", "peak MiB"], rows)
        fits = {b: exponent(series[f"{axis}/{b}"]) for b in ("glop", "flow")}
        doc.paragraph("Fitted exponent: " + ", ".join(f"{b} {e:.2f}" for b, e in fits.items())
                      + ".")
        doc.figure(plots.loglog_figure({b: series[f"{axis}/{b}"] for b in ("glop", "flow")},
                                       m.figures / f"scaling-{axis}.png", xlabel=label,
                                       fits=fits),
                   f"Planning time per step against {label} (log-log)")


def _others_section(doc: Document, m: _Measured) -> None:
    doc.heading("Predictors, engine and tournament")
    rows = []
    for name, b in sorted(m.benches.items()):
        if name.startswith(("test_defense_step", "test_backends_side", "test_grid_100",
                            "test_thesis_step_beside", "test_growth_with", "test_auto_rule")):
            continue
        extra = ", ".join(f"{k}: {v}" for k, v in b["extra_info"].items())
        rows.append([f"`{name}`", f"{1e3 * b['stats']['median']:.3f}", b["stats"]["rounds"],
                     extra])
    doc.table(["benchmark", "median ms", "rounds", "notes"], rows)
    grid = [(k, m.benches.get(f"test_grid_100_horizon_20[{k}]") or {}) for k in ("glop", "flow")]
    if all(b for _, b in grid):
        doc.paragraph("100 x 100 arena (10,000 sectors), N_p = 20, 3 v 3, one planning step: "
                      + ", ".join(f"{k} {b['stats']['median']:.3f} s median" for k, b in grid)
                      + " (targets: glop < 2 s, flow < 0.5 s).")


def _reproduce_section(doc: Document, m: _Measured) -> None:
    doc.heading("Reproduce")
    doc.code(f"tournament bench{' --quick' if m.quick else ''}  # from the checkout", "sh")
