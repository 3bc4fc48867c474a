"""``tournament report``: a run as Markdown and a self-contained HTML page with figures."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tournament.output import plots
from tournament.output.document import Document
from tournament.output.render import (
    arena_label,
    ci_text,
    difference_text,
    interval_text,
    pair_cell,
)
from tournament.output.viewer import viewer_assets, viewer_block, viewer_data
from tournament.plugins.manager import resolve_arena
from tournament.runs.store import LEAGUE_SAMPLE, Run, Store, db_option
from tournament.runs.summary import summary


def _pair_rows(cells: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    attackers = sorted({a for row in cells.values() for a in row})
    rows = []
    for d in sorted(cells):
        row = [f"`{d}`"]
        for a in attackers:
            cell = cells[d].get(a)
            if cell is None:
                row.append("")
                continue
            row.append("\n".join(part for part in pair_cell(cell) if part))
        rows.append(row)
    return ["defender \\ attacker", *[f"`{a}`" for a in attackers]], rows


def representative(matches: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The normal match whose infiltrations and interceptions are closest to the group's
    means (ties: the lowest seed)."""
    normal = [m for m in matches if m["status"] == "normal" and m.get("record")]
    if not normal:
        return None
    mi = np.mean([m["infiltrations"] for m in normal])
    mx = np.mean([m["interceptions"] for m in normal])
    return min(normal, key=lambda m: (abs(m["infiltrations"] - mi) + abs(m["interceptions"] - mx),
                                      m["seed_index"]))


SECTIONS = ("summary", "leaderboards", "pair tables", "planning times", "matches",
            "writing")
"""What ``write_report`` tells ``on_progress`` of, in order (one call each)."""

VIEWERS_PER_ARENA = 4
"""Interactive viewers a report embeds per arena at most."""


def _faults(matches: list[dict[str, Any]]) -> dict[str, int]:
    """Matches each strategy was at fault in (``strategy (team)`` -> count), most first."""
    counts: dict[str, int] = {}
    for m in matches:
        if m["status"] != "normal" and m.get("at_fault") in ("defender", "attacker"):
            key = f"{m[m['at_fault']]} ({m['at_fault']})"
            counts[key] = counts.get(key, 0) + 1
    return dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


def headline(data: dict[str, Any], faults: dict[str, int]) -> list[tuple[str, str]]:
    """A run's result in a few lines (what, then the text, `code` marked as in Markdown): the
    best defender and attacker with their intervals and margins, the game's value and its
    equilibrium mixtures, and the strategies at fault (``_faults``)."""
    boards = data["leaderboards"]
    lines = []
    if boards["defenders"]:
        d = boards["defenders"][0]
        lines.append(f"Best defender: `{d['strategy']}`, {ci_text(d['infiltrations_allowed'])} "
                     f"infiltrations allowed per match (interception rate "
                     f"{ci_text(d['interception_rate'])})"
                     + _margin(d.get("vs_next"), "fewer"))
    if boards["attackers"]:
        a = boards["attackers"][0]
        lines.append(f"Best attacker: `{a['strategy']}`, {ci_text(a['infiltrations'])} "
                     "infiltrations per match" + _margin(a.get("vs_next"), "more"))
    game = data.get("metagame")
    if game is not None:
        mix = {team: ", ".join(f"`{e['strategy']}` {e['mean']:.2f}" for e in game["nash"][team]
                               if e["mean"] >= 0.005) for team in ("defenders", "attackers")}
        lines.append(f"Game value: {interval_text(game['value'])} infiltrations per match; "
                     f"equilibrium mixtures: defenders {mix['defenders']}, attackers "
                     f"{mix['attackers']} (Nash weights)")
    lines.append("At fault: " + ("; ".join(f"`{k}` in {v} matches" for k, v in faults.items())
                                 if faults else "no strategy (every match ended normally)"))
    return [(line.split(": ", 1)[0], line.split(": ", 1)[1]) for line in lines]


def _margin(diff: dict[str, Any] | None, word: str) -> str:
    if not diff or not diff.get("n"):
        return ""
    gap = abs(diff["mean"])
    if diff["significant"]:
        return (f"; {gap:.2f} {word} than `{diff['strategy']}`, the next, a difference whose "
                "95 % interval excludes 0")
    return f"; not clearly ahead of `{diff['strategy']}`, the next (its interval includes 0)"


def pick_viewers(matches: list[dict[str, Any]], arena: str, boards: dict[str, Any],
                 limit: int = VIEWERS_PER_ARENA) -> list[tuple[str, dict[str, Any]]]:
    """Matches of ``arena`` worth watching, each with why it was chosen, none the same play
    as another: the top defender against the top attacker, the match with the most
    infiltrations, the one with the most interceptions, and a match a strategy was at fault
    in; each pairing's representative match, or the faulted match itself."""
    here = [m for m in matches if m["arena"] == arena and m.get("record")]
    out: list[tuple[str, dict[str, Any]]] = []
    seen: set[str] = set()

    def add(reason: str, match: dict[str, Any] | None) -> None:
        if match is None or len(out) >= limit:
            return
        record = match["record"]
        play = json.dumps([record["defender_positions"], record["attacker_positions"]])
        if play not in seen:
            seen.add(play)
            out.append((reason, match))

    pairings: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for m in here:
        pairings.setdefault((m["defender"], m["attacker"]), []).append(m)
    chosen = {k: representative(v) for k, v in pairings.items()}
    picks = {k: v for k, v in chosen.items() if v is not None}
    if boards["defenders"] and boards["attackers"]:
        top = (boards["defenders"][0]["strategy"], boards["attackers"][0]["strategy"])
        add("the top defender against the top attacker", picks.get(top))
    ranked = sorted(picks.values(), key=lambda m: (-m["infiltrations"], m["interceptions"],
                                                   m["id"]))
    if ranked:
        add("the pairing with the most infiltrations", ranked[0])
        add("the pairing with the most interceptions", min(
            picks.values(), key=lambda m: (-m["interceptions"], m["infiltrations"], m["id"])))
    add("a match a strategy was at fault in",
        next((m for m in here if m["status"] != "normal"), None))
    for m in ranked[1:]:
        add("another pairing", m)
    return out


@dataclass(frozen=True)
class _Run:
    """What every section of a run's report reads."""

    run: Run
    matches: list[dict[str, Any]]
    data: dict[str, Any]
    """The run's ``summary``."""
    figures: Path
    db: str = ""
    """`` --db PATH`` for the commands the report prints (``store.db_option``)."""
    league: dict[str, Any] | None = None
    """The answer the league that played the run last gave (``Store.league_answer``)."""
    changed: list[tuple[str, str]] | None = None
    """Its pairings (defender, attacker) stored from other code or settings than would play
    them now (``runner.changed_pairings``)."""

    @property
    def defenders(self) -> list[str]:
        """The defenders of the run, sorted."""
        return sorted(self.data["pairs"]["overall"])

    @property
    def attackers(self) -> list[str]:
        """The attackers of the run, sorted."""
        return sorted({a for row in self.data["pairs"]["overall"].values() for a in row})


def write_report(store: Store, run: Run, out: Path, *,
                 on_progress: Callable[[str], None] | None = None,
                 changed: list[tuple[str, str]] | None = None) -> tuple[Path, Path]:
    """Write ``out/report.md`` and ``out/index.html`` for a stored run, its result first
    (``on_progress`` is told each of ``SECTIONS`` as it is made; ``changed``: the pairings
    stored from other code than would play them now, said in its first lines)."""
    progress = on_progress or (lambda text: None)
    matches = list(store.matches(run.id, records=True))
    source = _Run(run, matches, summary(matches), out / "figures", db_option(store.path),
                  store.league_answer(run.id), changed)
    doc = Document(f"Tournament report: {run.name}")
    for name, section in zip(SECTIONS, _SECTION_WRITERS, strict=True):
        progress(name)
        section(doc, source)
    return doc.write(out)


def _place(part: dict[str, Any] | None) -> str:
    """A league place as the report writes it: in, out, or open with its share of draws."""
    if part is None:
        return ""
    word = "in" if part["in"] else "out"
    return word if part.get("settled") else f"{word}? ({part['p']:.0%})"


def _league_section(doc: Document, answer: dict[str, Any]) -> None:
    """The league's ranking, as it gave it, before the tables of its chosen matches."""
    doc.heading("League answer")
    doc.paragraph(f"As the league gave it, from {answer['used']} of the round robin's "
                  f"{answer['full']} matches ({answer['fraction']:.1%}); stopped: "
                  f"{answer['stopped']}. Intervals: {answer['confidence']:.0%} of "
                  f"{answer['draws']} draws; a place marked ? is open, with the share of draws "
                  "that put it there. " + LEAGUE_SAMPLE)
    nash = "nash" in answer["targets"]
    for team, better in (("defenders", "fewer"), ("attackers", "more")):
        doc.heading(f"League {team} ({better} infiltrations per match is better)", 3)
        rows = []
        for e in answer[team]:
            s, rank = e["score"], str(e["rank"])
            if "order" in e and not e["order"]["settled"]:
                rank += "?"
            row = [rank, e["strategy"], e["matches"],
                   f"{s['mean']:.2f} [{s['low']:.2f}, {s['high']:.2f}]",
                   "{}-{}".format(*e["rank_interval"]), _place(e["top"])]
            if nash:
                n = e["nash"]
                row += [f"{n['weight']:.3f} [{n['low']:.3f}, {n['high']:.3f}]", _place(n)]
            rows.append(row)
        doc.table(["rank", "strategy", "matches", "infiltrations", "rank interval",
                   f"top {answer['top']}", *(["Nash weight", "support"] if nash else [])],
                  rows)


def _summary_section(doc: Document, r: _Run) -> None:
    run, data = r.run, r.data
    if r.league:
        _league_section(doc, r.league)
    doc.paragraph(f"{run.stored} of {run.total} matches stored; started {run.started}, "
                  f"{run.state if run.finished or run.stopped else 'finished not yet'}. "
                  "Statuses: "
                  + ", ".join(f"{k} {v}" for k, v in sorted(data["statuses"].items())) + ".")
    if r.changed:
        doc.paragraph(f"{len(r.changed)} of its pairings were stored from other code or "
                      "settings than would play them now (a strategy's code, the tool's "
                      "code or an arena changed since), and are shown as stored: "
                      + ", ".join(f"`{d}` against `{a}`" for d, a in r.changed) + ".")
    doc.heading("Summary")
    doc.table(["", "result (95 % bootstrap intervals over seeds)"],
              [list(line) for line in headline(data, _faults(r.matches))])
    doc.paragraph("I: mean infiltrations per match, X: mean interceptions per match, with 95 % "
                  "bootstrap confidence intervals over seeds. A pairing that played the same "
                  "match on every seed (deterministic strategies from fixed starts) is said so "
                  "in the pair tables. Every pairing plays seed index i from the same match "
                  "seed (the same starts and scripts), and the leaderboards weigh every match "
                  "alike.")


def _leaderboards_section(doc: Document, r: _Run) -> None:
    boards = r.data["leaderboards"]
    doc.heading("Leaderboards")
    doc.paragraph("vs next: the paired difference in infiltrations to the one ranked below (same "
                  "arenas, opponents and seeds) with its 95 % bootstrap interval over seeds; "
                  "* where the interval excludes 0.")
    doc.table(["rank", "defender", "matches", "infiltrations allowed", "interception rate",
               "faults", "vs next"],
              [[e["rank"], f"`{e['strategy']}`", e["matches"], ci_text(e["infiltrations_allowed"]),
                ci_text(e["interception_rate"]), e["faults"], difference_text(e.get("vs_next"))]
               for e in boards["defenders"]])
    doc.table(["rank", "attacker", "matches", "infiltrations", "losses", "faults", "vs next"],
              [[e["rank"], f"`{e['strategy']}`", e["matches"], ci_text(e["infiltrations"]),
                ci_text(e["losses"]), e["faults"], difference_text(e.get("vs_next"))]
               for e in boards["attackers"]])
    game = r.data.get("metagame")
    if game is not None:
        _metagame(doc, game)


def _metagame(doc: Document, game: dict[str, Any]) -> None:
    doc.heading("Meta-game")
    doc.paragraph(
        "Defenders against attackers as a zero-sum matrix game whose payoff is the mean "
        "number of infiltrations per match, all arenas pooled. The game's value is "
        f"{interval_text(game['value'])} infiltrations per match: a defender mixture holds "
        "every attacker to it, and an attacker mixture reaches it against every defender. "
        "Nash weights are those of the equilibrium mixtures (of several, the one with the "
        "smallest largest weight), solved with GLOP; alpha-rank masses are the stationary "
        f"distribution of the multi-population alpha-rank model (m = {game['alpharank']['m']}"
        f", alpha = {game['alpharank']['alpha']:g}). 95 % intervals from "
        f"{game['rounds']} resamples of the {game['seeds']} seeds.")
    for team in ("defenders", "attackers"):
        mass = {e["strategy"]: e for e in game["alpharank"][team]}
        doc.table([team[:-1], "Nash weight", "alpha-rank mass"],
                  [[f"`{e['strategy']}`", interval_text(e), interval_text(mass[e["strategy"]])]
                   for e in game["nash"][team]])


def _pair_tables_section(doc: Document, r: _Run) -> None:
    doc.heading("Pair tables")
    for arena, cells in r.data["pairs"].items():
        doc.heading(arena_label(arena), 3)
        headers, rows = _pair_rows(cells)
        doc.table(headers, rows)
    overall = r.data["pairs"]["overall"]
    defenders, attackers = r.defenders, r.attackers
    grids = {}
    for key, label in (("infiltrations", "infiltrations per match"),
                       ("interceptions", "interceptions per match")):
        grid = np.full((len(defenders), len(attackers)), np.nan)
        for i, d in enumerate(defenders):
            for j, a in enumerate(attackers):
                if a in overall[d]:
                    grid[i, j] = overall[d][a][key]["mean"]
        grids[label] = grid
    doc.figure(plots.heatmap_figure(defenders, attackers, grids, r.figures / "pairs.png"),
               "Mean infiltrations and interceptions per match, defender x attacker, all arenas")
    boxes = {"infiltrations allowed, by defender": {
        d: [m["infiltrations"] for m in r.matches if m["defender"] == d] for d in defenders},
        "infiltrations achieved, by attacker": {
        a: [m["infiltrations"] for m in r.matches if m["attacker"] == a] for a in attackers}}
    doc.figure(plots.box_figure(boxes, r.figures / "infiltrations.png", ylabel="per match"),
               "Distribution of infiltrations per match")


def _planning_section(doc: Document, r: _Run) -> None:
    planning = r.data["planning"]
    doc.heading("Planning time per step")
    doc.table(["team", "strategy", "steps", "mean ms", "median ms", "p95 ms", "max ms",
               "LP build ms", "LP solve ms", "LP variables"],
              [[p["team"], f"`{p['strategy']}`", p["steps"],
                *[f"{1e3 * p[k]:.3f}" if k in p else "-"
                  for k in ("mean_s", "median_s", "p95_s", "max_s", "build_mean_s",
                            "solve_mean_s")],
                f"{p['variables_mean']:.0f}" if "variables_mean" in p else "-"]
               for p in planning])
    times: dict[str, dict[str, list[float]]] = {"defenders": {}, "attackers": {}}
    lp_labels, build, solve = [], [], []
    for m in r.matches:
        for team in ("defender", "attacker"):
            entry = m["planning"].get(team)
            if entry and entry.get("time"):
                times[f"{team}s"].setdefault(m[team], []).extend(entry["time"])
    for p in planning:
        bars = (1e3 * p.get("build_mean_s", 0.0), 1e3 * p.get("solve_mean_s", np.nan))
        if np.isfinite(bars).all():  # a strategy's own figures: 1e308 s is not drawn
            lp_labels.append(f"{p['team'][0]}: {p['strategy']}")
            build.append(bars[0])
            solve.append(bars[1])
    doc.figure(plots.box_figure(times, r.figures / "planning.png", log=True,
                                ylabel="seconds per step (log)"),
               "Planning time per step by strategy variant (log scale)")
    if lp_labels:
        doc.figure(plots.stacked_bars(lp_labels, {"build": build, "solve": solve},
                                      r.figures / "lp_time.png", ylabel="ms per step (mean)"),
                   "LP planners: build vs solve time per step")


def _configuration_section(doc: Document, r: _Run) -> None:
    doc.heading("Configuration and software")
    doc.code(json.dumps(r.run.config, indent=2), "json")
    doc.table(["software", "version"], [[k, v] for k, v in sorted(r.run.versions.items())])


def path_arenas(loaded: dict[str, Any]) -> list[str]:
    """The arenas whose path plots a report draws: the thesis's arena where the run has it,
    and the largest other one."""
    names = [n for n in loaded if loaded[n].name == "thesis-300"]
    rest = [n for n in loaded if n not in names]
    if rest:
        names.append(max(rest, key=lambda a: (loaded[a].n_sectors, a)))
    return names


def _matches_section(doc: Document, r: _Run) -> None:
    matches, config, figures = r.matches, r.run.config, r.figures
    defenders, attackers = r.defenders, r.attackers
    doc.heading("Matches on the arena")
    loaded = {}
    for name in config["arenas"]:
        try:
            loaded[name] = resolve_arena(name, config.get("rules", {}))
        except Exception:  # an arena file that has moved: its path plots are left out
            doc.paragraph(f"Arena {name!r} could not be loaded; its path plots and viewers are "
                          "left out.")
    for arena_name in path_arenas(loaded):
        arena = loaded[arena_name]
        chosen = []
        for d in defenders:
            for a in attackers:
                group = [m for m in matches if m["arena"] == arena_name and m["defender"] == d
                         and m["attacker"] == a]
                pick = representative(group)
                if pick is not None:
                    chosen.append((f"{arena.name}: {d} vs {a}, seed {pick['seed_index']}: "
                                   f"I {pick['infiltrations']}, X {pick['interceptions']}",
                                   pick["record"]))
        if chosen:  # every pairing
            slug = "".join(c if c.isalnum() or c in "-_" else "_" for c in arena.name)
            doc.figure(plots.path_figure(arena, chosen, figures / f"paths-{slug}.png",
                                         columns=4),
                       f"Representative matches on {arena.name}, one for each of the "
                       f"{len(chosen)} pairings (blue: defenders, red: attackers, x: "
                       "interception, star: infiltration)")
    first = sorted(loaded, key=lambda n: loaded[n].name != "thesis-300")  # the thesis's first
    viewers = [(name, pick) for name in first
               for pick in pick_viewers(matches, name, r.data["leaderboards"])]
    if viewers:
        doc.heading("Watch them", 3)
        doc.paragraph("Interactive replays (in the HTML page): click a viewer, then space plays "
                      "and pauses, the arrow keys step, home and end jump.")
        for name, (reason, m) in viewers:
            title = (f"{arena_label(name)}: {m['defender']} vs {m['attacker']}, seed "
                     f"{m['seed_index']} (match {m['id']}), {reason}: I {m['infiltrations']}, "
                     f"X {m['interceptions']}")
            doc.embed(viewer_block(viewer_data(loaded[name], m["record"], title=title)),
                      f"- {title} (`tournament view {m['id']}{r.db}`)", head=viewer_assets())


_SECTION_WRITERS: tuple[Callable[[Document, _Run], None], ...] = (
    _summary_section, _leaderboards_section, _pair_tables_section, _planning_section,
    _matches_section, _configuration_section)
"""The writer of each of ``SECTIONS``, in order."""
