"""Terminal renderings of arenas and matches with Rich."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich import box
from rich.markup import escape
from rich.table import Table
from rich.text import Text

if TYPE_CHECKING:
    from tournament.game.arena import Arena
    from tournament.game.record import MatchRecord

_DZ, _LZ = "on dark_red", "on grey23"


def board(arena: Arena, record: MatchRecord | None = None, step: int | None = None) -> Text:
    """The arena as a grid of two-character cells, with paths and unit positions up to ``step``.

    ``D0`` a defender, ``A1`` an active attacker, ``X1`` an intercepted one, ``!1`` one that
    infiltrated; dots are where units have been; ``##`` obstacles, ``[]`` the DZ and `` -`` the
    low-energy zone (also coloured: red background the DZ, grey the low-energy zone), so that
    the board reads without colours too (``legend`` says it in one line).
    """
    n = arena.n_sectors
    cells = ["  "] * n
    styles = [""] * n
    for s in arena.low_energy_zone:
        cells[s], styles[s] = " -", _LZ
    for s in arena.defense_zone:
        cells[s], styles[s] = "[]", _DZ
    for s in arena.obstacles:
        cells[s], styles[s] = "##", "grey50"
    marks: dict[int, tuple[str, str]] = {}
    if record is not None:
        last = record.steps if step is None else min(step, record.steps)
        for positions, style in ((record.attacker_positions, "red"),
                                 (record.defender_positions, "blue")):
            for sectors in positions[: last + 1]:
                for s in sectors:
                    marks.setdefault(s, (" ·", style))
        for s, (mark, style) in marks.items():
            cells[s] = mark
            styles[s] = f"{style} {_background(arena, s)}"
        status = record.attacker_status(last)
        for i, s in enumerate(record.attacker_positions[last]):
            glyph = {"active": "A", "intercepted": "X", "infiltrated": "!"}[status[i]]
            cells[s] = f"{glyph}{i % 10}"
            styles[s] = f"bold red {_background(arena, s)}"
        for i, s in enumerate(record.defender_positions[last]):
            if cells[s][0] == "X":
                continue
            cells[s] = f"D{i % 10}"
            styles[s] = f"bold bright_blue {_background(arena, s)}"
    text = Text()
    for row in range(arena.height):
        for col in range(arena.width):
            s = row * arena.width + col
            text.append(cells[s], style=styles[s].strip() or None)
        text.append("\n")
    return text


LEGEND = ("D0 defender   A1 attacker   X1 intercepted (over any D)   "
          "!1 infiltrated   · visited   ## obstacle   [] defense zone   - low-energy zone")


ARENA_GLYPHS = ("##", "[]", "- ")
"""The legend entries of a board with no match on it: the arena's own sectors."""


def legend(width: int | None = None, *, match: bool = True) -> Text:
    """What the board's cells mean (``match`` off: an arena's board, its own sectors only):
    one line, or lines of at most ``width`` columns broken between entries, never inside one
    ("low-energy zone" stays whole)."""
    lines = [""]
    for entry in LEGEND.split("   "):
        if not match and not entry.startswith(ARENA_GLYPHS):
            continue
        joined = f"{lines[-1]}   {entry}" if lines[-1] else entry
        if lines[-1] and width is not None and len(joined) > width:
            lines.append(entry)
        else:
            lines[-1] = joined
    return Text("\n".join(lines), style="dim")


def _background(arena: Arena, sector: int) -> str:
    if arena.dz_mask[sector]:
        return _DZ
    if arena.lz_mask[sector]:
        return _LZ
    return ""


def summary_table(record: MatchRecord) -> Table:
    """A two-column table of a match's identity and outcome."""
    out = record.outcome
    table = Table(show_header=False, box=None, pad_edge=False)
    table.add_column(style="bold")
    table.add_column()
    status = record.status if record.status == "normal" else f"[red]{record.status}[/red]"
    rows = [
        ("arena", f"{record.arena} (digest {record.arena_digest})"),
        ("defender", record.defender),
        ("attacker", record.attacker),
        ("seed", str(record.seed)),
        ("engine", record.engine + (" " + ", ".join(
            f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
            for k, v in record.extra.get("options", {}).items()) if record.extra else "")),
        ("status", status if record.end == record.status else f"{status}, ended by {record.end}"),
        ("steps", f"{record.steps} of at most {record.max_steps}"),
        ("infiltrations", str(out.infiltrations)),
        ("interceptions", str(out.interceptions)),
        ("still active", str(out.active_attackers)),
        *([("forfeit", f"{out.forfeited} active attacker(s) scored against the "
                       f"{record.at_fault} at fault (board: {out.raw['infiltrations']} in, "
                       f"{out.raw['interceptions']} intercepted)")] if out.forfeited else []),
        ("attacker paths", ", ".join(f"{x:.1f}" for x in out.attacker_path_lengths)),
        ("defender travel", ", ".join(f"{x:.1f}" for x in out.defender_distance)),
    ]
    for team in ("defender", "attacker"):
        times = record.planning_time.get(team, [])
        if times:
            rows.append((f"{team} planning",
                         f"mean {1e3 * out.planning_mean_s[team]:.3f} ms, "
                         f"max {1e3 * out.planning_max_s[team]:.3f} ms per step"))
    for team, counts in record.extra.get("messages", {}).items():
        rows.append((f"{team} network",
                     f"state {counts['state_delivered']}/{counts['state_sent']} delivered, "
                     f"orders {counts['orders_delivered']}/{counts['orders_sent']} delivered, "
                     f"{counts['orders_over_bandwidth']} over bandwidth"))
    if record.message:
        rows.append(("message", f"[red]{escape(record.message)}[/red]"))
    for key, value in rows:
        table.add_row(key, value if key in ("status", "message") else escape(value))
    return table


def ci_text(stat: dict[str, float], digits: int = 2) -> str:
    """``mean [low, high]``, or ``-`` without data."""
    if stat.get("n", 0) == 0 or stat["mean"] != stat["mean"]:
        return "-"
    return f"{stat['mean']:.{digits}f} [{stat['low']:.{digits}f}, {stat['high']:.{digits}f}]"


def pair_cell(cell: dict[str, Any]) -> tuple[str, str | None, str | None]:
    """A pair-table cell's parts: the I and X lines, a note (a pairing that never varied
    shows its value, not an interval), and its strategies' faults."""
    if cell.get("identical"):
        stats = (f"I {cell['infiltrations']['mean']:.2f}\n"
                 f"X {cell['interceptions']['mean']:.2f}")
        note = f"same match on all {cell['identical']} seeds"
    else:
        stats = f"I {ci_text(cell['infiltrations'])}\nX {ci_text(cell['interceptions'])}"
        note = None
    faults = cell["faults"]
    return stats, note, f"{faults} fault{'' if faults == 1 else 's'}" if faults else None


def wrappable(label: str) -> str:
    """A variant label as shown in tables: a space after ':' and each ',' so that a narrow
    column breaks it between parameters (the spaced form parses as the same spec)."""
    name, sep, rest = label.partition(":")
    return name + (": " + rest.replace(",", ", ") if sep else "")


def compact(value: float) -> str:
    """A positive number in about four significant figures, never in exponent form."""
    if value >= 100:
        return f"{value:.0f}"
    if value >= 10:
        return f"{value:.1f}"
    if value >= 1:
        return f"{value:.2f}"
    return f"{value:.3f}"


def name_width(labels: Any, cap: int = 20) -> int:
    """The width a column of labels needs so that no word of them is split."""
    words = [w for label in labels for w in wrappable(label).split()]
    return min(max((len(w) for w in words), default=4), cap)


def arena_label(spec: str) -> str:
    """How an arena of a tournament is named in tables: a file given by path by its stem."""
    if spec.endswith(".toml") or "/" in spec or os.sep in spec:
        return Path(spec).stem
    return spec


def pair_tables(pairs: dict[str, Any]) -> list[Table]:
    """One defenders x attackers table per arena and one overall: mean infiltrations (I) and
    interceptions (X) per match with 95 % bootstrap intervals."""
    tables = []
    for arena, cells in pairs.items():
        attackers = sorted({a for row in cells.values() for a in row})
        caption = None
        if arena == "overall":  # collapsed matches: say how that weighs them
            caption = ("overall pools each pairing's distinct matches: one that every seed "
                       "plays alike (fixed paths) counts once; the leaderboards and the "
                       "meta-game weigh every match alike")
        table = Table(title=f"{escape(arena_label(arena))}: infiltrations / interceptions per "
                            "match, 95 % CI",
                      show_lines=True, caption=caption)
        table.add_column("defender \\ attacker", style="bold", overflow="fold",
                         min_width=name_width(cells))
        for a in attackers:
            table.add_column(escape(wrappable(a)), overflow="fold", min_width=12)
        for d in sorted(cells):
            row = [escape(wrappable(d))]
            for a in attackers:
                cell = cells[d].get(a)
                if cell is None:
                    row.append("")
                    continue
                stats, note, faults = pair_cell(cell)
                row.append(stats + (f"\n[dim]{note}[/dim]" if note else "")
                           + (f"\n[red]{faults}[/red]" if faults else ""))
            table.add_row(*row)
        tables.append(table)
    return tables


def difference_text(diff: dict[str, Any] | None, digits: int = 2) -> str:
    """A paired difference as ``+mean [low, high]``, with ``*`` when its interval excludes 0;
    ``-`` without common matches."""
    if not diff or diff.get("n", 0) == 0:
        return "-"
    mark = " *" if diff["significant"] else ""
    return (f"{diff['mean']:+.{digits}f} [{diff['low']:+.{digits}f}, "
            f"{diff['high']:+.{digits}f}]{mark}")


NEXT_NOTE = ("vs next: paired difference in infiltrations to the one ranked below (same arenas, "
             "opponents, seeds); * where its 95 % interval excludes 0 (the intervals: --json, "
             "tournament compare)")


def next_text(diff: dict[str, Any] | None) -> str:
    """A leaderboard's ``vs next`` cell: the paired difference, ``*`` when significant."""
    if not diff or diff.get("n", 0) == 0:
        return "-"
    return f"{diff['mean']:+.2f}" + (" *" if diff["significant"] else "  ")


def leaderboard_tables(boards: dict[str, list[dict[str, Any]]]) -> list[Table]:
    """The defender and attacker leaderboards, each entry with its paired difference to the
    next (a faults column only where some strategy's fault ended a match; match counts are
    in the pair tables and ``--json``)."""
    layout = (("defenders", "defender", "Defenders (fewest infiltrations allowed first)",
               (("infiltrations", "infiltrations_allowed"),
                ("interception rate", "interception_rate"))),
              ("attackers", "attacker", "Attackers (most infiltrations first)",
               (("infiltrations", "infiltrations"), ("losses", "losses"))))
    out = []
    for key, label, title, stats in layout:
        entries = boards[key]
        faults = any(e["faults"] for e in entries)
        table = Table(title=title, caption=NEXT_NOTE, box=box.SIMPLE_HEAD, pad_edge=False)
        table.add_column("#", no_wrap=True, justify="right")
        table.add_column(label, overflow="fold",
                         min_width=name_width(e["strategy"] for e in entries))
        for name, _ in stats:  # intervals stay whole: the names fold first
            table.add_column(name, justify="right", no_wrap=True, min_width=17)
        for col in (*(("faults",) if faults else ()), "vs next"):
            table.add_column(col, justify="right", no_wrap=True)
        for e in entries:
            table.add_row(str(e["rank"]), escape(wrappable(e["strategy"])),
                          *(ci_text(e[field]) for _, field in stats),
                          *((str(e["faults"]),) if faults else ()),
                          next_text(e.get("vs_next")))
        out.append(table)
    return out


def interval_text(stat: dict[str, float], digits: int = 2) -> str:
    """``mean [low, high]`` of a statistic without a count."""
    return f"{stat['mean']:.{digits}f} [{stat['low']:.{digits}f}, {stat['high']:.{digits}f}]"


def metagame_tables(game: dict[str, Any] | None) -> list[Table]:
    """The meta-game: each strategy's Nash weight and alpha-rank mass, per team."""
    if game is None:
        return []
    out = []
    for team in ("defenders", "attackers"):
        rank = {e["strategy"]: e for e in game["alpharank"][team]}
        table = Table(title=f"Meta-game, {team}: Nash equilibrium mixture and alpha-rank mass",
                      caption=(f"game value {interval_text(game['value'])} infiltrations per "
                               f"match; 95 % intervals from {game['rounds']} resamples of "
                               f"{game['seeds']} seeds") if team == "attackers" else None)
        table.add_column(team[:-1], overflow="fold",
                         min_width=name_width(e["strategy"] for e in game["nash"][team]))
        table.add_column("Nash weight", justify="right")
        table.add_column("alpha-rank mass", justify="right")
        for e in game["nash"][team]:
            table.add_row(escape(wrappable(e["strategy"])), interval_text(e),
                          interval_text(rank[e["strategy"]]))
        out.append(table)
    return out


def planning_table(rows: list[dict[str, Any]]) -> Table:
    """Planning time per step by strategy variant, and LP build/solve time and size."""
    table = Table(title="Planning time per step, ms (d: defender, a: attacker)",
                  box=box.SIMPLE_HEAD, collapse_padding=True)
    table.add_column("strategy", overflow="fold",
                     min_width=name_width(f"d: {r['strategy']}" for r in rows))
    for col in ("steps", "mean", "median", "p95", "max", "build", "solve", "vars"):
        table.add_column(col, no_wrap=True, justify="right")

    def ms(row: dict[str, Any], key: str) -> str:
        return compact(1e3 * row[key]) if key in row else "-"

    for r in rows:
        table.add_row(f"{r['team'][0]}: {escape(wrappable(r['strategy']))}", str(r["steps"]),
                      ms(r, "mean_s"),
                      ms(r, "median_s"), ms(r, "p95_s"), ms(r, "max_s"),
                      ms(r, "build_mean_s"), ms(r, "solve_mean_s"),
                      f"{r['variables_mean']:.0f}" if "variables_mean" in r else "-")
    return table
