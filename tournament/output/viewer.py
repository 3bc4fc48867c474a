"""The match viewer: one self-contained HTML page (canvas, inline script, style and data) that
plays a match back in the browser, and the blocks the report and the server embed it with."""

from __future__ import annotations

import base64
import html
import json
from importlib import resources
from typing import Any

import numpy as np

from tournament.errors import SpecError
from tournament.game.arena import Arena
from tournament.plugins.manager import arena_registry

FREE, OBSTACLE, DZ, LZ = 0, 1, 2, 3
"""Codes of the arena's cells in the viewer's data."""

FIGURE_LABELS = {
    "predict_s": "prediction time", "build_s": "LP build time", "solve_s": "LP solve time",
    "round_s": "rounding time", "planning_s": "planning time", "variables": "LP variables",
    "constraints": "LP constraints", "objective": "objective", "integral": "integral solution",
    "status": "solver status", "proven": "optimality proven", "backend": "LP backend",
    "reduction": "reduction", "cache_hit": "prediction cache hit",
}
"""Readable names of the figures strategies report about a step (``Strategy.step`` info)."""


def figure_label(key: str) -> str:
    """A readable name of a strategy's figure: its known label, or the key in words."""
    return FIGURE_LABELS.get(key) or key.removesuffix("_s").replace("_", " ") + (
        " time" if key.endswith("_s") else "")


def figure_value(key: str, value: Any) -> str:
    """A strategy's figure as text: times (``*_s``) in ms, 0/1 flags as no/yes."""
    if isinstance(value, bool) or (key in ("proven", "integral", "cache_hit")
                                   and value in (0, 1)):
        return "yes" if value else "no"
    if key.endswith("_s") and isinstance(value, int | float):
        return f"{1e3 * value:.3f} ms"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _pack(values: Any, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(values, dtype=dtype).tobytes()).decode()


def _cells(arena: Arena) -> np.ndarray:
    cells = np.full(arena.n_sectors, FREE, dtype=np.uint8)
    cells[list(arena.low_energy_zone)] = LZ
    cells[list(arena.defense_zone)] = DZ
    cells[list(arena.obstacles)] = OBSTACLE
    return cells


def _figures(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """A team's per-step figures by column: key -> (label, one text per step, "" if none)."""
    keys: dict[str, None] = {}
    for row in rows:
        if isinstance(row, dict):
            keys.update(dict.fromkeys(str(k) for k in row))
    return {"keys": list(keys), "labels": [figure_label(k) for k in keys],
            "values": [[figure_value(k, row[k]) if isinstance(row, dict) and k in row else ""
                        for row in rows] for k in keys]}


def viewer_data(arena: Arena, record: dict[str, Any], *, title: str | None = None
                ) -> dict[str, Any]:
    """What the viewer's script reads: the arena's cells and a match's positions, packed
    (little-endian base64), its events, planning times, figures and Cornell-engine extras."""
    steps = int(record["steps"])
    d_pos = np.asarray(record["defender_positions"], dtype=np.int64).reshape(steps + 1, -1)
    a_pos = np.asarray(record["attacker_positions"], dtype=np.int64).reshape(steps + 1, -1)
    wide = arena.n_sectors > 0xFFFF
    kind = "<u4" if wide else "<u2"
    planning = {team: _pack(np.asarray(record["planning_time"].get(team, []), dtype=float),
                            "<f4") for team in ("defender", "attacker")}
    figures = {team: _figures(record.get("figures", {}).get(team, []))
               for team in ("defender", "attacker")}
    data: dict[str, Any] = {
        "title": title or f"{record['defender']} vs {record['attacker']} on {record['arena']}, "
                          f"seed {record['seed']}",
        "arena": {"name": arena.name, "width": arena.width, "height": arena.height,
                  "cells": _pack(_cells(arena), "u1"), "dz_centre": arena.dz_centre},
        "match": {**{k: record.get(k) for k in ("arena", "defender", "attacker", "engine",
                                                "status", "end", "message", "at_fault",
                                                "max_steps", "rules", "oracle")},
                  "seed": str(record["seed"])},  # 64-bit: more than a JavaScript number holds
        "steps": steps, "nd": int(d_pos.shape[1]), "na": int(a_pos.shape[1]),
        "bits": 32 if wide else 16,
        "defenders": _pack(d_pos, kind), "attackers": _pack(a_pos, kind),
        "events": [[e["step"], e["kind"], e["attacker"], e["sector"],
                    -1 if e.get("defender") is None else e["defender"], bool(e.get("swap"))]
                   for e in record["events"]],
        "planning": planning, "figures": figures,
    }
    extra = record.get("extra") or {}
    if extra.get("options"):
        data["options"] = extra["options"]
    if extra.get("messages"):
        data["messages"] = extra["messages"]
    trajectories = extra.get("trajectories")
    if trajectories:
        frames = len(trajectories.get("defender", []))
        sub = (frames - 1) // steps if steps else 1
        if frames == steps * sub + 1 and len(trajectories.get("attacker", [])) == frames:
            data["trajectories"] = {"substeps": sub, "frames": frames, **{
                team: _pack(np.asarray(trajectories[team], dtype=float).reshape(frames, -1),
                            "<f4") for team in ("defender", "attacker")}}
    return data


def arena_of(record: Any, source: str, arena: str | None = None) -> Arena:
    """The arena a match record was played on (``arena``: a name or file to use instead of
    the record's), checked against the record: its digest, and every sector on its grid."""
    found = arena_registry().resolve(arena or record.arena)
    if found.digest != record.arena_digest:
        raise SpecError(f"{source}: arena {found.name!r} is not the one the match was played on "
                        f"(digest {found.digest}, record {record.arena_digest}); give --arena")
    for key in ("defender_positions", "attacker_positions"):
        sectors = [s for row in getattr(record, key) for s in row]
        if sectors and not 0 <= min(sectors) <= max(sectors) < found.n_sectors:
            raise SpecError(f"{source}: {key}: sectors off the grid of arena {found.name!r} "
                            f"(ids 0-{found.n_sectors - 1})")
    return found


def asset(name: str) -> str:
    """The text of one of the viewer's files shipped with the package (``web/``)."""
    return resources.files("tournament").joinpath("web", name).read_text(encoding="utf-8")


def _json_script(data: dict[str, Any]) -> str:
    # No "<" at all in the element: "</script>" would end it, and "<!--" with "<script" (in
    # a figure or a message of a strategy's) would make the parser run past its real end.
    text = json.dumps(data, separators=(",", ":")).replace("<", "\\u003c")
    return f"<script type='application/json' class='rfv-data'>{text}</script>"


def viewer_block(data: dict[str, Any]) -> str:
    """One viewer's HTML (its data in the page; ``viewer_assets`` must be in the page once)."""
    return f"<div class='rfv' tabindex='0'>{_json_script(data)}</div>"


def viewer_assets() -> str:
    """The viewer's style and script, to put once in a page of viewer blocks."""
    return f"<style>{asset('viewer.css')}</style><script>{asset('viewer.js')}</script>"


def viewer_page(arena: Arena, record: dict[str, Any], *, title: str | None = None) -> str:
    """A whole HTML page showing one match."""
    data = viewer_data(arena, record, title=title)
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>{html.escape(data['title'])}</title>"
            f"{viewer_assets()}</head><body class='rfv-page'>{viewer_block(data)}</body></html>")
