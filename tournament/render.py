"""Terminal renderings of arenas and matches with Rich."""

from __future__ import annotations

from rich.markup import escape
from rich.table import Table
from rich.text import Text

from tournament.arena import Arena
from tournament.record import MatchRecord

_DZ, _LZ = "on dark_red", "on grey23"


def board(arena: Arena, record: MatchRecord | None = None, step: int | None = None) -> Text:
    """The arena as a grid of two-character cells, with paths and unit positions up to ``step``.

    ``D0`` a defender, ``A1`` an active attacker, ``X1`` an intercepted one, ``!1`` one that
    infiltrated; dots are where units have been; ``##`` obstacles; red background the DZ, grey
    the low-energy zone.
    """
    n = arena.n_sectors
    cells = ["  "] * n
    styles = [""] * n
    for s in arena.low_energy_zone:
        styles[s] = _LZ
    for s in arena.defense_zone:
        styles[s] = _DZ
    for s in arena.obstacles:
        cells[s], styles[s] = "##", "grey50"
    marks: dict[int, tuple[str, str]] = {}
    if record is not None:
        last = record.steps if step is None else min(step, record.steps)
        for positions, style in ((record.attacker_positions, "red"),
                                 (record.defender_positions, "blue")):
            for row in positions[: last + 1]:
                for s in row:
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
        ("status", f"{status}, ended by {record.end}"),
        ("steps", f"{record.steps} of at most {record.max_steps}"),
        ("infiltrations", str(out.infiltrations)),
        ("interceptions", str(out.interceptions)),
        ("still active", str(out.active_attackers)),
        ("attacker paths", ", ".join(f"{x:.1f}" for x in out.attacker_path_lengths)),
        ("defender travel", ", ".join(f"{x:.1f}" for x in out.defender_distance)),
    ]
    for team in ("defender", "attacker"):
        times = record.planning_time.get(team, [])
        if times:
            rows.append((f"{team} planning",
                         f"mean {1e3 * out.planning_mean_s[team]:.3f} ms, "
                         f"max {1e3 * out.planning_max_s[team]:.3f} ms per step"))
    if record.message:
        rows.append(("message", f"[red]{escape(record.message)}[/red]"))
    for key, value in rows:
        table.add_row(key, value if key in ("status", "message") else escape(value))
    return table
