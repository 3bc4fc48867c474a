"""``tournament serve``: a read-only web view of a results database (the standard library's
``ThreadingHTTPServer``, no framework). Its pages: the runs, a run's leaderboards, meta-game,
pair tables and planning times, its matches with filters, ``compare`` between two strategies,
and any match in the viewer. Pages refresh themselves while a ``tournament run`` writes to the
database (they poll ``/api/state``). The database is opened read-only (``mode=ro``) for each
request and never written; nothing but these pages is served."""

from __future__ import annotations

import html
import json
import re
import threading
import time
from collections.abc import Callable
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, quote, urlencode, urlsplit

from tournament.choices import MATCH_STATUSES
from tournament.errors import TournamentError
from tournament.game.record import record_from_data
from tournament.output.render import arena_label, ci_text, difference_text, interval_text, pair_cell
from tournament.output.report import headline
from tournament.output.viewer import arena_of, viewer_page
from tournament.runs.store import Run, Store
from tournament.runs.summary import (
    PLANNING_SAMPLE,
    SUMMARY_VERSION,
    common_team,
    paired_difference,
    summary,
)
from tournament.variant import parse_variant

PAGE_SIZE = 100
"""Matches a match list shows per page."""

LOOPBACK = ("127.0.0.1", "localhost", "::1")

_CSS = """
body { font: 14px/1.45 system-ui, sans-serif; color: #222; margin: 0; background: #fafafa; }
header { background: #23395d; color: #fff; padding: 0.5rem 1rem; display: flex; gap: 1rem;
         align-items: baseline; flex-wrap: wrap; }
header a { color: #fff; } header .db { opacity: 0.75; font-size: 12px; }
main { padding: 0.5rem 1rem 2rem; max-width: 80rem; }
table { border-collapse: collapse; margin: 0.5rem 0 1.2rem; font-size: 13px; background: #fff; }
th, td { border: 1px solid #ddd; padding: 0.2rem 0.5rem; text-align: left; vertical-align: top; }
th { background: #f0f2f5; }
td.n { text-align: right; font-variant-numeric: tabular-nums; }
.bad { color: #b00020; } .note { color: #666; font-size: 12px; }
form { margin: 0.4rem 0 0.8rem; display: flex; gap: 0.5rem; flex-wrap: wrap; align-items: end; }
label { font-size: 12px; color: #444; display: flex; flex-direction: column; }
#live { font-size: 12px; }
"""

_LIVE_JS = """
(function () {
  var state = null, every = %d;
  function refresh() {
    var url = location.pathname + location.search + (location.search ? "&" : "?") + "partial=1";
    return fetch(url, {cache: "no-store"}).then(function (r) { return r.text(); })
      .then(function (text) {
        document.getElementById("content").innerHTML = text;
        document.body.setAttribute("data-updates",
          +(document.body.getAttribute("data-updates") || 0) + 1);
      });
  }
  function poll() {
    fetch("/api/state", {cache: "no-store"}).then(function (r) { return r.text(); })
      .then(function (text) {
        var changed = state !== null && text !== state;
        state = text;
        document.getElementById("live").textContent = "live: checked " +
          new Date().toLocaleTimeString();
        return changed ? refresh() : null;
      })
      .catch(function () { document.getElementById("live").textContent = "not reachable"; })
      .then(function () { setTimeout(poll, every); });
  }
  poll();
})();
"""


def esc(value: Any) -> str:
    """Text made safe for HTML (quotes too)."""
    return html.escape(str(value), quote=True)


def _table(headers: list[str], rows: list[list[str]], numeric: tuple[int, ...] = ()) -> str:
    """A table of cells that are HTML already."""
    head = "".join(f"<th>{esc(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(
        f"<td class='n'>{c}</td>" if i in numeric else f"<td>{c}</td>"
        for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _metagame_section(game: dict[str, Any] | None) -> list[str]:
    """A run page's meta-game: its value, and each team's Nash weights and alpha-rank mass."""
    if game is None:
        return []
    out = ["<h2>Meta-game</h2>",
           f"<p>Game value {interval_text(game['value'])} infiltrations per match "
           f"(95 % intervals from {game['rounds']} resamples of {game['seeds']} seeds).</p>"]
    for team in ("defenders", "attackers"):
        mass = {e["strategy"]: e for e in game["alpharank"][team]}
        out.append(_table([team[:-1], "Nash weight", "alpha-rank mass"],
                          [[esc(e["strategy"]), interval_text(e),
                            interval_text(mass[e["strategy"]])]
                           for e in game["nash"][team]], (1, 2)))
    return out


def _ms(row: dict[str, Any], key: str) -> str:
    return f"{1e3 * row[key]:.3f}" if key in row else "-"


def _planning_section(data: dict[str, Any]) -> list[str]:
    """A run page's planning times per step, and its matches by status."""
    statuses = ", ".join(f"{esc(k)} {v}" for k, v in sorted(data["statuses"].items()))
    return ["<h2>Planning time per step (ms)</h2>",
            _table(["team", "strategy", "steps", "mean", "median", "p95", "max", "LP build",
                    "LP solve", "LP variables"],
                   [[r["team"], esc(r["strategy"]), str(r["steps"]),
                     *[_ms(r, k) for k in ("mean_s", "median_s", "p95_s", "max_s",
                                           "build_mean_s", "solve_mean_s")],
                     f"{r['variables_mean']:.0f}" if "variables_mean" in r else "-"]
                    for r in data["planning"]], tuple(range(2, 10))),
            f"<p>{data['matches']} matches: {statuses}</p>"]


class Response:
    """A page or a JSON document to send."""

    def __init__(self, body: str | bytes, kind: str = "text/html; charset=utf-8",
                 status: HTTPStatus = HTTPStatus.OK) -> None:
        self.body = body.encode() if isinstance(body, str) else body
        self.kind, self.status = kind, status


class Site:
    """The pages of one results database; each request reads it afresh, read-only."""

    def __init__(self, db: str | Path, *, poll: float = 2.0) -> None:
        self.db = Path(db)
        self.poll = poll
        self.lock = threading.Lock()
        self.summaries: dict[int, tuple[list[int], dict[str, Any], float, float]] = {}
        self.compared: dict[tuple[Any, ...], tuple[str, dict[str, Any]]] = {}
        with self.store():  # a missing or foreign file is refused now, not on a request
            pass

    def store(self) -> Store:
        """The database, opened read-only (``Store`` opens it with ``mode=ro``)."""
        return Store(self.db, readonly=True, timeout=5.0)

    # -- dispatch ---------------------------------------------------------------------------

    def respond(self, target: str) -> Response:
        """The response to a GET of ``target`` (a path with its query)."""
        url = urlsplit(target)
        query = {k: v[-1] for k, v in parse_qs(url.query).items()}
        partial = query.pop("partial", None) == "1"
        parts = [p for p in url.path.split("/") if p]
        routes: dict[tuple[str, ...], Callable[..., tuple[str, str]]] = {
            (): self.runs_page, ("run",): self.run_page, ("matches",): self.matches_page,
            ("compare",): self.compare_page}
        try:
            if parts == ["api", "state"]:
                return Response(json.dumps(self.state()), "application/json")
            if len(parts) == 2 and parts[0] == "match" and parts[1].isdigit():
                return Response(self.match_page(int(parts[1])))
            key = tuple(parts[:1])
            if key in routes and len(parts) == (0 if not key else 2) and (
                    not key or parts[1].isdigit()):
                title, content = routes[key](*(int(p) for p in parts[1:]), query=query)
                return Response(content if partial else self.page(title, content))
        except TournamentError as exc:
            return Response(self.page("Not found", f"<p class='bad'>{esc(exc)}</p>"),
                            status=HTTPStatus.NOT_FOUND)
        return Response(self.page("Not found", "<p class='bad'>No such page.</p>"),
                        status=HTTPStatus.NOT_FOUND)

    def page(self, title: str, content: str) -> str:
        """A whole page around its content, with the script that keeps it up to date."""
        return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
                f"<title>{esc(title)}</title><style>{_CSS}</style></head><body>"
                f"<header><strong><a href='/'>RoboFlag results</a></strong>"
                f"<span>{esc(title)}</span><span class='db'>{esc(self.db)} (read-only)</span>"
                "<span id='live'></span></header>"
                f"<main id='content'>{content}</main>"
                f"<script>{_LIVE_JS % round(1000 * self.poll)}</script></body></html>")

    # -- data -------------------------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        """What changes while a run is played, read in constant time: the newest match's id
        (matches are only ever added, or deleted with their run) and the runs."""
        with self.store() as store:
            runs = store.db.execute("SELECT id, name, total, finished FROM runs ORDER BY id"
                                    ).fetchall()
            last = store.db.execute("SELECT MAX(id) FROM matches").fetchone()[0]
        return {"last": last or 0, "runs": [{"id": r[0], "name": r[1], "total": r[2],
                                             "finished": r[3]} for r in runs]}

    def summary(self, store: Store, run: Run) -> tuple[dict[str, Any], int]:
        """A run's summary (``tournament show``'s) and the matches it counts. One kept from
        an earlier request is reused while the run is unchanged, or, while a run is being
        played, for a few times as long as it took to make (never written to the store)."""
        key = [*store.summary_key(run.id), SUMMARY_VERSION]
        with self.lock:
            kept = self.summaries.get(run.id)
        if kept is not None and (kept[0] == key or time.monotonic() - kept[2] < max(
                2.0, 4 * kept[3])):
            return kept[1], kept[0][0]
        data = store.cached_summary(run.id, key)
        started = time.monotonic()
        if data is None:
            data = summary(store.summary_table(run.id),
                           store.planning_sample(run.id, PLANNING_SAMPLE))
        data = {**data, "faults": _faults(store, run.id)}
        with self.lock:
            self.summaries[run.id] = (key, data, time.monotonic(), time.monotonic() - started)
        return data, key[0]

    # -- pages ------------------------------------------------------------------------------

    def runs_page(self, query: dict[str, str]) -> tuple[str, str]:
        """Every run in the database."""
        with self.store() as store:
            runs = store.runs()
        rows = []
        for r in runs:
            c = r.config
            rows.append([
                f"<a href='/run/{r.id}'>{esc(r.name)}</a>", str(r.id),
                f"<a href='/matches/{r.id}'>{r.stored} / {r.total}</a>", esc(r.started),
                esc(r.finished) if r.finished else f"league stopped: {esc(r.stopped)}"
                if r.stopped else "<span class='bad'>unfinished</span>",
                f"{len(c['defenders'])} x {len(c['attackers'])} x {len(c['arenas'])} x "
                f"{c['seeds']}"])
        table = _table(["run", "id", "matches", "started", "finished",
                        "defenders x attackers x arenas x seeds"], rows, (1, 2)) if rows else (
            "<p>No runs yet: <code>tournament run</code> stores them here.</p>")
        return "Runs", f"<h1>Runs</h1>{table}"

    def run_page(self, run_id: int, query: dict[str, str]) -> tuple[str, str]:
        """A run: leaderboards with intervals, the meta-game, pair tables, planning times."""
        with self.store() as store:
            run = store.run(run_id)
            data, counted = self.summary(store, run)
        out = [*self._run_head(run, data, counted), *self._leaderboards(run, data),
               *_metagame_section(data.get("metagame")), *self._pair_sections(run, data),
               *_planning_section(data)]
        return f"run {run.name}", "".join(out)

    def _run_head(self, run: Run, data: dict[str, Any], counted: int) -> list[str]:
        summary_rows = [[esc(what), re.sub(r"`([^`]+)`", r"<code>\1</code>", esc(text))]
                        for what, text in headline(data, data["faults"])]
        return [f"<h1>Run {esc(run.name)}</h1>",
                f"<p>{run.stored} of {run.total} matches stored"
                + (f" (the tables count {counted}; they catch up as the run goes on)"
                   if counted != run.stored else "")
                + f"; started {esc(run.started)}, "
                + (esc(run.state) if run.finished or run.stopped else
                   "<span class='bad'>unfinished</span>")
                + f". <a href='/matches/{run.id}'>Matches</a> · "
                f"<a href='/compare/{run.id}'>Compare two strategies</a></p>",
                _table(["", "result (95 % bootstrap intervals over seeds)"], summary_rows),
                "<p class='note'>95 % bootstrap intervals over seeds. vs next: the paired "
                "difference in infiltrations to the one ranked below; * where its interval "
                "excludes 0.</p>"]

    def _leaderboards(self, run: Run, data: dict[str, Any]) -> list[str]:
        boards = data["leaderboards"]
        return [
            "<h2>Defenders (fewest infiltrations allowed first)</h2>",
            _table(["#", "defender", "matches", "infiltrations allowed", "interception rate",
                    "faults", "vs next"],
                   [[str(e["rank"]), self._strategy(run, e["strategy"], "defender"),
                     str(e["matches"]), ci_text(e["infiltrations_allowed"]),
                     ci_text(e["interception_rate"]), str(e["faults"]),
                     difference_text(e.get("vs_next"))] for e in boards["defenders"]],
                   (0, 2, 3, 4, 5, 6)),
            "<h2>Attackers (most infiltrations first)</h2>",
            _table(["#", "attacker", "matches", "infiltrations", "losses", "faults", "vs next"],
                   [[str(e["rank"]), self._strategy(run, e["strategy"], "attacker"),
                     str(e["matches"]), ci_text(e["infiltrations"]), ci_text(e["losses"]),
                     str(e["faults"]), difference_text(e.get("vs_next"))]
                    for e in boards["attackers"]], (0, 2, 3, 4, 5, 6)),
        ]

    def _pair_sections(self, run: Run, data: dict[str, Any]) -> list[str]:
        out = ["<h2>Pair tables</h2><p class='note'>I: infiltrations, X: interceptions per "
               "match. A cell links to its matches.</p>"]
        for arena, cells in data["pairs"].items():
            out.append(f"<h3>{esc(arena_label(arena))}</h3>")
            attackers = sorted({a for row in cells.values() for a in row})
            rows = [[esc(d), *(self._pair_cell(run, arena, d, a, cells[d].get(a))
                               for a in attackers)] for d in sorted(cells)]
            out.append(_table(["defender \\ attacker", *attackers], rows))
        return out

    def _pair_cell(self, run: Run, arena: str, defender: str, attacker: str,
                   cell: dict[str, Any] | None) -> str:
        if cell is None:
            return ""
        stats, note, faults = pair_cell(cell)
        filters = {"defender": defender, "attacker": attacker}
        if arena != "overall":
            filters["arena"] = arena
        return (f"<a href='/matches/{run.id}?{esc(urlencode(filters))}'>"
                + esc(stats).replace("\n", "<br>") + "</a>"
                + (f"<br><span class='note'>{esc(note)}</span>" if note else "")
                + (f"<br><span class='bad'>{esc(faults)}</span>" if faults else ""))

    def _strategy(self, run: Run, name: str, team: str) -> str:
        return (f"<a href='/matches/{run.id}?{esc(urlencode({team: name}))}'>{esc(name)}</a>")

    def matches_page(self, run_id: int, query: dict[str, str]) -> tuple[str, str]:
        """A run's matches, newest first, filtered by arena, strategy, status."""
        with self.store() as store:
            run = store.run(run_id)
            config = run.config
            where = ["+run_id = ?"]  # newest first by id: no sort
            args: list[Any] = [run.id]
            for key in ("arena", "defender", "attacker", "status"):
                if query.get(key):
                    where.append(f"{key} = ?")
                    args.append(query[key])
            if query.get("strategy"):
                where.append("(defender = ? OR attacker = ?)")
                args += [query["strategy"]] * 2
            offset = int(query["offset"]) if query.get("offset", "").isdigit() else 0
            total = store.db.execute(
                f"SELECT COUNT(*) FROM matches WHERE {' AND '.join(where).lstrip('+')}",
                args).fetchone()[0]
            rows = store.db.execute(
                "SELECT id, arena, defender, attacker, seed_index, status, at_fault, steps, "
                f"infiltrations, interceptions FROM matches WHERE {' AND '.join(where)} "
                "ORDER BY id DESC LIMIT ? OFFSET ?", [*args, PAGE_SIZE, offset]).fetchall()
        choices = {"arena": config["arenas"], "defender": config["defenders"],
                   "attacker": config["attackers"],
                   "strategy": sorted({*config["defenders"], *config["attackers"]}),
                   "status": list(MATCH_STATUSES)}
        form = [f"<form method='get' action='/matches/{run.id}'>"]
        for key, values in choices.items():
            options = "".join(
                f"<option value='{esc(v)}'{' selected' if query.get(key) == v else ''}>"
                f"{esc(arena_label(v) if key == 'arena' else v)}</option>" for v in values)
            form.append(f"<label>{key}<select name='{key}'><option value=''>any</option>"
                        f"{options}</select></label>")
        form.append("<button type='submit'>filter</button></form>")
        table = _table(["id", "arena", "defender", "attacker", "seed", "status", "steps", "I",
                        "X"],
                       [[f"<a href='/match/{r[0]}'>{r[0]}</a>", esc(arena_label(r[1])),
                         esc(r[2]), esc(r[3]), str(r[4]),
                         esc(r[5]) if r[5] == "normal" else
                         f"<span class='bad'>{esc(r[5])} ({esc(r[6] or '?')})</span>",
                         str(r[7]), str(r[8]), str(r[9])] for r in rows], (0, 4, 6, 7, 8))
        shown = (f"<p>{total} matches{' match the filters' if len(where) > 1 else ''}; "
                 f"{offset + 1 if rows else 0}-{offset + len(rows)} shown, newest first.")
        if offset + len(rows) < total:
            more = {k: v for k, v in query.items() if k != "offset"}
            more["offset"] = str(offset + PAGE_SIZE)
            shown += f" <a href='/matches/{run.id}?{esc(urlencode(more))}'>next page</a>"
        shown += "</p>"
        return (f"matches of {run.name}",
                f"<h1>Matches of <a href='/run/{run.id}'>{esc(run.name)}</a></h1>"
                + "".join(form) + shown + table)

    def compare_page(self, run_id: int, query: dict[str, str]) -> tuple[str, str]:
        """``tournament compare``: the paired difference of two strategies of one team."""
        with self.store() as store:
            run = store.run(run_id)
            strategies = sorted({*run.config["defenders"], *run.config["attackers"]})
            first, second = query.get("first", ""), query.get("second", "")
            by = "opponent" if query.get("by") == "opponent" else "arena"
            team = query.get("team") if query.get("team") in ("defender", "attacker") else None
            result = ""
            if first and second:
                try:
                    first, second = (parse_variant(v).label for v in (first, second))
                    if first == second:
                        raise TournamentError("name two different strategies")
                    team, diffs = self.comparison(store, run, first, second, team, by)
                    better = "fewer" if team == "defender" else "more"
                    result = (f"<h2>{esc(first)} minus {esc(second)}: infiltrations per match "
                              f"({team}s; {better} is better)</h2>" + _table(
                                  [by, "paired matches", "difference"],
                                  [[esc(arena_label(g) if by == "arena" else g), str(d["n"]),
                                    difference_text(d)] for g, d in diffs.items()], (1, 2)))
                    overall = diffs["overall"]
                    if overall["significant"]:
                        good = (overall["mean"] < 0) == (team == "defender")
                        win, lose = (first, second) if good else (second, first)
                        result += (f"<p><strong>{esc(win)}</strong> beats {esc(lose)} (95 % "
                                   "interval excludes 0)</p>")
                    else:
                        result += "<p>No significant difference overall.</p>"
                except TournamentError as exc:
                    result = f"<p class='bad'>{esc(exc)}</p>"

        def select(name: str, chosen: str) -> str:
            options = "".join(f"<option{' selected' if s == chosen else ''}>{esc(s)}</option>"
                              for s in strategies)
            return f"<label>{name}<select name='{name}'>{options}</select></label>"

        form = (f"<form method='get' action='/compare/{run.id}'>{select('first', first)}"
                f"{select('second', second)}<label>by<select name='by'>"
                + "".join(f"<option{' selected' if b == by else ''}>{b}</option>"
                          for b in ("arena", "opponent"))
                + "</select></label><label>team<select name='team'><option value=''>either"
                  "</option>"
                + "".join(f"<option{' selected' if t == team else ''}>{t}</option>"
                          for t in ("defender", "attacker"))
                + "</select></label><button type='submit'>compare</button></form>")
        return (f"compare in {run.name}",
                f"<h1>Compare two strategies of <a href='/run/{run.id}'>{esc(run.name)}</a>"
                "</h1><p class='note'>Paired over the same opponents, arenas and seeds, with "
                "95 % bootstrap intervals over seeds; * where the interval excludes 0.</p>"
                + form + result)

    def comparison(self, store: Store, run: Run, first: str, second: str, team: str | None,
                   by: str) -> tuple[str, dict[str, Any]]:
        """``tournament compare``'s differences (kept while the run's matches are the same)."""
        key = (run.id, *store.summary_key(run.id), first, second, team, by)
        with self.lock:
            kept = self.compared.get(key)
        if kept is not None:
            return kept
        rows = list(store.summary_rows(run.id))
        team = common_team(rows, first, second, team)
        column = "arena" if by == "arena" else ("attacker" if team == "defender" else "defender")
        groups = sorted({m[column] for m in rows if m[team] in (first, second)})
        diffs = {g: paired_difference([m for m in rows if m[column] == g], team, first,
                                      second) for g in groups}
        diffs["overall"] = paired_difference(rows, team, first, second)
        with self.lock:
            if len(self.compared) > 64:
                self.compared.clear()
            self.compared[key] = (team, diffs)
        return team, diffs

    def match_page(self, match_id: int) -> str:
        """One stored match in the viewer."""
        with self.store() as store:
            data = store.match_record(match_id)
            run_id = store.db.execute("SELECT run_id FROM matches WHERE id = ?",
                                      (match_id,)).fetchone()[0]
        record = record_from_data(data, f"match {match_id}")
        arena = arena_of(record, f"match {match_id}")
        page = viewer_page(arena, data, title=f"match {match_id}: {record.defender} vs "
                                              f"{record.attacker} on {record.arena}, seed "
                                              f"{record.seed}")
        back = (f"<p style='font:13px system-ui'><a href='/matches/{run_id}'>&larr; matches "
                f"of run {run_id}</a> · <a href='/'>runs</a></p>")
        return page.replace("<body class='rfv-page'>", f"<body class='rfv-page'>{back}", 1)


def _faults(store: Store, run_id: int) -> dict[str, int]:
    """Matches each strategy was at fault in (``strategy (team)`` -> count), most first."""
    faults: dict[str, int] = {}
    for d, a, team, n in store.db.execute(
            "SELECT defender, attacker, at_fault, COUNT(*) FROM matches WHERE run_id = ? AND "
            "status != 'normal' AND at_fault IS NOT NULL GROUP BY 1, 2, 3", (run_id,)):
        key = f"{d if team == 'defender' else a} ({team})"
        faults[key] = faults.get(key, 0) + n
    return dict(sorted(faults.items(), key=lambda kv: (-kv[1], kv[0])))


class Handler(BaseHTTPRequestHandler):
    """GET and HEAD of the site's pages; nothing else."""

    site: Site
    hosts: frozenset[str] | None = None
    server_version = "tournament-serve"

    def do_GET(self) -> None:
        """Send a page."""
        self._send(head=False)

    def do_HEAD(self) -> None:
        """Send a page's headers."""
        self._send(head=True)

    def _send(self, head: bool) -> None:
        host = (self.headers.get("Host") or "").lower()
        if self.hosts is not None and host not in self.hosts:
            # A page of another site that names this server (DNS rebinding) is refused.
            response = Response("unknown Host", "text/plain; charset=utf-8",
                                HTTPStatus.MISDIRECTED_REQUEST)
        else:
            try:
                response = self.site.respond(self.path)
            except Exception as exc:  # a damaged or locked database: said, never a crash
                response = Response(f"error: {exc}", "text/plain; charset=utf-8",
                                    HTTPStatus.INTERNAL_SERVER_ERROR)
        self.send_response(response.status)
        self.send_header("Content-Type", response.kind)
        self.send_header("Content-Length", str(len(response.body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Content-Security-Policy",
                         "default-src 'none'; script-src 'unsafe-inline'; style-src "
                         "'unsafe-inline'; img-src data:; connect-src 'self'; form-action "
                         "'self'; base-uri 'none'; frame-ancestors 'none'")
        self.end_headers()
        if not head:
            self.wfile.write(response.body)

    def log_message(self, format: str, *args: Any) -> None:
        """Requests are not logged."""


def make_server(db: str | Path, host: str = "127.0.0.1", port: int = 0, *,
                poll: float = 2.0) -> ThreadingHTTPServer:
    """A server of ``db``'s pages bound to ``host``:``port`` (0: any free port), not yet
    serving (call ``serve_forever``)."""
    site = Site(db, poll=poll)
    server = ThreadingHTTPServer((host, port), Handler)
    server.daemon_threads = True
    bound = server.server_address[1]
    hosts = None
    if host in LOOPBACK:
        hosts = frozenset(f"{h}:{bound}" for h in ("127.0.0.1", "localhost", "[::1]"))
    server.RequestHandlerClass = type("SiteHandler", (Handler,), {"site": site, "hosts": hosts})
    return server


def url_of(server: ThreadingHTTPServer) -> str:
    """The address people open."""
    host, port = server.server_address[:2]
    shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
    return f"http://{quote(str(shown))}:{port}/"
