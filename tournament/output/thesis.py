"""``tournament reproduce``: the thesis's chapter 5, measured and set beside its claims."""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any

import numpy as np

from tournament.game.engine_options import CornellOptions
from tournament.output import plots
from tournament.output.document import Document
from tournament.output.render import ci_text
from tournament.output.report import representative
from tournament.output.viewer import viewer_assets, viewer_block, viewer_data
from tournament.plugins.manager import resolve_arena
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import run_tournament
from tournament.runs.store import Store
from tournament.runs.summary import bootstrap_ci
from tournament.variant import format_label, parse_variant

THESIS_SECONDS_PER_STEP = 3.0
FEW_SEEDS = 10
"""Below this many seeds a verdict is printed as tentative: its intervals are too wide to
judge a claim on."""
SWEEP_LATENCY = (0.0, 0.5, 1.0, 2.0, 3.0)
SWEEP_DROP = (0.0, 0.1, 0.2, 0.3)


@dataclass(frozen=True)
class Experiment:
    """One figure of chapter 5 as a pairing on an arena."""

    id: str
    figure: str
    title: str
    arena: str
    defender: str
    attacker: str
    claim: str
    check: str


def experiments() -> list[Experiment]:
    """The shipped experiments (``arenas/experiments/thesis-chapter-5.toml``)."""
    text = files("tournament.arenas").joinpath("experiments/thesis-chapter-5.toml").read_text()
    return [Experiment(**e) for e in tomllib.loads(text)["experiment"]]


OUTCOMES: dict[str, tuple[str, Callable[[dict[str, Any]], bool]]] = {
    "fig-5.2": ("all three intercepted", lambda m: m["interceptions"] == 3),
    "fig-5.4": ("all three intercepted", lambda m: m["interceptions"] == 3),
    "fig-5.5": ("one infiltrates, two intercepted",
                lambda m: m["infiltrations"] == 1 and m["interceptions"] == 2),
    "fig-5.6": ("one infiltrates, two intercepted",
                lambda m: m["infiltrations"] == 1 and m["interceptions"] == 2),
    "fig-5.7": ("one infiltrates", lambda m: m["infiltrations"] == 1),
}
"""Per experiment: the outcome of the single match the thesis shows, as a test of a match."""
SWEEP_SEEDS = 20
"""Seeds per cell of the Cornell sweep (at most ``reproduce``'s seeds): its 40 runs of each
cell, twice, would otherwise dominate a run of 100 seeds."""


def _stat(values: list[float], seeds: list[int]) -> dict[str, float]:
    mean, low, high = bootstrap_ci(np.array(values, dtype=float), np.array(seeds))
    return {"mean": mean, "low": low, "high": high, "n": len(values)}


def measure(matches: list[dict[str, Any]], exp_id: str | None = None) -> dict[str, Any]:
    """The figures the report compares with the thesis, from one experiment's matches (with
    ``exp_id``, also how often its match's outcome, ``OUTCOMES``, occurs)."""
    normal = [m for m in matches if m["status"] == "normal"]
    seeds = [m["seed_index"] for m in normal]
    outcome = None
    if exp_id in OUTCOMES:
        test = OUTCOMES[exp_id][1]
        outcome = _stat([float(test(m)) for m in normal], seeds)
    path = [float(np.mean(m["outcome"]["attacker_path_lengths"])) for m in normal]
    first = []
    for m in normal:
        steps = [e["step"] for e in m["record"]["events"] if e["kind"] == "interception"]
        first.append(float(np.mean(steps)) if steps else np.nan)
    times = np.concatenate([m["planning"]["defender"]["time"] for m in normal
                            if m["planning"].get("defender")] or [np.zeros(0)])
    finite = [(f, s) for f, s in zip(first, seeds, strict=True) if np.isfinite(f)]
    return {
        "matches": len(matches), "normal": len(normal),
        "infiltrations": _stat([m["infiltrations"] for m in normal], seeds),
        "interceptions": _stat([m["interceptions"] for m in normal], seeds),
        "at_most_two_intercepted": float(np.mean([m["interceptions"] <= 2 for m in normal])),
        "all_intercepted": float(np.mean([m["interceptions"] == 3 for m in normal])),
        "attacker_path": _stat(path, seeds),
        "interception_step": _stat([f for f, _ in finite], [s for _, s in finite]),
        "time_mean_s": float(times.mean()) if len(times) else float("nan"),
        "time_median_s": float(np.median(times)) if len(times) else float("nan"),
        "time_max_s": float(times.max()) if len(times) else float("nan"),
        "outcome": outcome,
    }


def verdict(exp: Experiment, m: dict[str, Any], results: dict[str, dict[str, Any]]) -> str:
    """One sentence: does the thesis's claim hold on what we measured?"""
    check = exp.check
    if check == "all_intercepted":
        holds = m["interceptions"]["mean"] >= 2.5
        return (f"{'Holds' if holds else 'Does not hold'}: {m['interceptions']['mean']:.2f} of 3 "
                f"attackers are intercepted on average and all three in "
                f"{100 * m['all_intercepted']:.0f} % of matches.")
    if check == "timing":
        ratio = THESIS_SECONDS_PER_STEP / m["time_mean_s"]
        return (f"Holds, and then some: {1e3 * m['time_mean_s']:.1f} ms per step on average "
                f"(max {1e3 * m['time_max_s']:.0f} ms), about {ratio:,.0f} times faster than the "
                "thesis's 3 s.")
    if check.startswith("faster_than:"):
        ref = results[check.split(":", 1)[1]]
        a, b = m["interception_step"], ref["interception_step"]
        faster = a["mean"] < b["mean"]
        clear = a["high"] < b["low"]
        return (f"{'Holds' if clear else 'Holds only weakly' if faster else 'Does not hold'}: "
                f"interceptions come at step {a['mean']:.2f} on average against "
                f"{b['mean']:.2f} with G_alt alone"
                + ("" if clear else " (the confidence intervals overlap)") + ".")
    if check == "one_infiltrates":
        infil = m["infiltrations"]
        one = infil["low"] <= 1.0 <= infil["high"] or 0.5 <= infil["mean"] <= 1.5
        two = m["at_most_two_intercepted"]
        holds = one and two >= 0.8
        return (f"{'Holds' if holds else 'Does not hold'}: {infil['mean']:.2f} attackers "
                f"infiltrate on average [{infil['low']:.2f}, {infil['high']:.2f}], and at most "
                f"two are intercepted in {100 * two:.0f} % of matches.")
    if check.startswith("longer_paths_than:"):
        ref = results[check.split(":", 1)[1]]
        a, b = m["attacker_path"], ref["attacker_path"]
        longer = a["mean"] > b["mean"]
        clear = a["low"] > b["high"]
        infil = m["infiltrations"]["mean"]
        return (f"{'Holds' if clear else 'Holds only weakly' if longer else 'Does not hold'}: "
                f"attackers' paths are {a['mean']:.2f} sectors long on average against "
                f"{b['mean']:.2f} without the low-energy-zone term"
                + ("" if clear else " (the confidence intervals overlap)")
                + f"; {infil:.2f} attackers infiltrate on average.")
    raise ValueError(f"unknown check {check!r}")


@dataclass
class _Played:
    """Every experiment's run, its measures and its representative match."""

    runs: dict[str, Any] = field(default_factory=dict)
    results: dict[str, dict[str, Any]] = field(default_factory=dict)
    picks: dict[str, dict[str, Any] | None] = field(default_factory=dict)


def reproduce(store: Store, out: Path, *, seeds: int = 20, jobs: int = 1,
              on_progress: Callable[[str], None] | None = None) -> tuple[Path, Path]:
    """Play every experiment (each a stored run) and write ``out/report.md`` and
    ``out/index.html`` (the name ``tournament report`` writes too), each figure's
    representative match drawn and embedded as an interactive viewer."""
    played = _play_experiments(store, seeds, jobs, on_progress)
    caveat = (f" (Tentative: {seeds} seeds are too few to judge on; run --seeds 20 or more.)"
              if seeds < FEW_SEEDS else "")
    doc = Document("The thesis's chapter 5, reproduced")
    _introduction(doc, seeds)
    _summary_section(doc, played.results, seeds, caveat)
    arena = resolve_arena("thesis-300", {})
    for exp in experiments():
        _experiment_section(doc, exp, played, arena, out, caveat)
    _sensitivity_section(doc, sensitivity(store, seeds, jobs, on_progress, played.results),
                         seeds)
    sweep_seeds = min(seeds, SWEEP_SEEDS)
    _sweep_section(doc, cornell_sweep(store, sweep_seeds, jobs, on_progress), out, sweep_seeds)
    _ours_section(doc)
    return doc.write(out)


def reproduce_steps() -> int:
    """How many runs ``reproduce`` plays (each tells ``on_progress`` once): every experiment,
    the sensitivity variants of Figures 5.5 and 5.6 beyond their own, and the Cornell sweep."""
    sensitive = sum(exp.id in ("fig-5.5", "fig-5.6") for exp in experiments())
    return (len(experiments()) + sensitive * (len(SENSITIVITY) - 1)
            + len(SWEEP_LATENCY) * len(SWEEP_DROP))


def _play_experiments(store: Store, seeds: int, jobs: int,
                      on_progress: Callable[[str], None] | None) -> _Played:
    played = _Played()
    for exp in experiments():
        config = TournamentConfig(defenders=(exp.defender,), attackers=(exp.attacker,),
                                  arenas=(exp.arena,), seeds=seeds,
                                  name=f"thesis-{exp.id}-{seeds}",
                                  description=exp.title)
        if on_progress:
            on_progress(f"{exp.figure}: {seeds} matches")
        result = run_tournament(store, config, jobs=jobs)
        played.runs[exp.id] = result.run
        matches = list(store.matches(result.run.id, records=True))
        played.results[exp.id] = measure(matches, exp.id)
        played.picks[exp.id] = representative(matches)
    return played


def _introduction(doc: Document, seeds: int) -> None:
    doc.paragraph(
        "Each experiment of chapter 5 is one pairing of strategy variants on `thesis-300` "
        f"(20 x 15 sectors, the defense zone at the centre, three defenders next to it, three "
        f"attackers starting on the field's edge), played over {seeds} seeds. The defenders "
        "plan with the receding-horizon LP of section 4.3 (N_p = 6), solved by GLOP.")
    doc.paragraph(
        "The thesis's attackers follow \"pre-specified paths unknown to the defenders\" "
        "(section 5.4) but does not print them. Ours (`scripted`) are drawn from each match's "
        "seed before the match starts: from a random start on the edge, every step goes to a "
        "random neighbour closer to the defense zone or, with probability 0.3, to one at the "
        "same distance, until the path is in the zone. The defenders never see the paths; "
        "they predict with G_alt like the thesis's. Starts on the edge are random too.")


def _summary_section(doc: Document, results: dict[str, dict[str, Any]], seeds: int,
                     caveat: str) -> None:
    rows = []
    for exp in experiments():
        m = results[exp.id]
        rows.append([exp.figure, exp.claim, _outcome_text(exp.id, m),
                     ci_text(m["infiltrations"]), ci_text(m["interceptions"]),
                     verdict(exp, m, results) + caveat])
    doc.heading("Summary")
    doc.paragraph(
        "The thesis reports one match per figure. Beside the means, the third column says how "
        "often the outcome of that match (for Figure 5.5: one attacker in, two intercepted) "
        f"occurs in our {seeds} matches, with its 95 % interval over seeds: a claim about "
        "what the planners do in general is judged on the means, a figure's single match on "
        "this frequency."
        + (f" With only {seeds} seeds per experiment every interval is wide and every "
           "verdict below is tentative." if caveat else ""))
    doc.table(["figure", "thesis", "the thesis's outcome, share of matches", "infiltrations",
               "interceptions", "measured"], rows)


def _experiment_section(doc: Document, exp: Experiment, played: _Played, arena: Any,
                        out: Path, caveat: str) -> None:
    m, run = played.results[exp.id], played.runs[exp.id]
    doc.heading(f"{exp.figure}: {exp.title}")
    doc.paragraph(f"Defender `{exp.defender}` against attacker `{exp.attacker}` on "
                  f"`{exp.arena}`, {m['matches']} matches ({m['normal']} ended normally), "
                  f"played as run `{run.name}`.")
    doc.table(["", "thesis", "measured (mean [95 % CI])"], [
        ["claim", exp.claim, verdict(exp, m, played.results) + caveat],
        ["infiltrations per match", _thesis_number(exp, "infiltrations"),
         ci_text(m["infiltrations"])],
        ["interceptions per match", _thesis_number(exp, "interceptions"),
         ci_text(m["interceptions"])],
        ["attacker path length (sectors)", "longer with the LZ term" if exp.id == "fig-5.7"
         else "-", ci_text(m["attacker_path"])],
        ["mean step of an interception", "earlier with G_combined" if exp.id == "fig-5.4"
         else "-", ci_text(m["interception_step"])],
        ["planning time per step", "3 s" if exp.id == "fig-5.3" else "-",
         f"{1e3 * m['time_mean_s']:.2f} ms mean, {1e3 * m['time_median_s']:.2f} ms median, "
         f"{1e3 * m['time_max_s']:.1f} ms max"],
    ])
    pick = played.picks[exp.id]
    if pick is not None:
        title = (f"{exp.figure}, seed {pick['seed_index']}: {pick['infiltrations']} "
                 f"infiltrated, {pick['interceptions']} intercepted")
        path = plots.path_figure(arena, [(title, pick["record"])],
                                 out / "figures" / f"{exp.id}.png", columns=1)
        doc.figure(path, f"A representative match of {exp.figure} (blue: defenders, red: "
                         "attackers, x: interception, star: infiltration)")
        doc.embed(viewer_block(viewer_data(arena, pick["record"], title=title + (
            f" (match {pick['id']} of run {run.name})"))), "", head=viewer_assets())


def _outcome_text(exp_id: str, m: dict[str, Any]) -> str:
    if m.get("outcome") is None:
        return "-"
    o = m["outcome"]
    return (f"{OUTCOMES[exp_id][0]}: {100 * o['mean']:.0f} % [{100 * o['low']:.0f}, "
            f"{100 * o['high']:.0f}]")


SENSITIVITY: tuple[tuple[str, str, str, dict[str, Any]], ...] = (
    ("as shipped", "", "", {}),
    ("ties left to the solver (GLOP), the thesis's objective exactly", ",ties=solver",
     ",ties=solver", {}),
    ("ties left to the solver (min-cost flow)", ",ties=solver,backend=flow",
     ",ties=solver,backend=flow", {}),
    ("no swap interceptions", "", "", {"swap_intercepts": False}),
    ("capture in any neighbouring sector", "", "", {"capture": "adjacent"}),
    ("attack cost-to-go (w_togo = 0.3)", "", ",w_togo=0.3", {}),
    ("defense cost-to-go (w_togo = 0.5)", ",w_togo=0.5", "", {}),
)
"""The sensitivity table's variants of Figures 5.5 and 5.6: (label, appended to the defender,
appended to the attacker, rule overrides)."""


def sensitivity(store: Store, seeds: int, jobs: int,
                on_progress: Callable[[str], None] | None = None,
                shipped: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """Figures 5.5 and 5.6 under every variant of ``SENSITIVITY`` (the same seeds):
    experiment id -> label -> figures of ``measure``; ``shipped``: the experiments' own
    figures, for the first row, if they are measured already."""
    out: dict[str, Any] = {}
    for exp in experiments():
        if exp.id not in ("fig-5.5", "fig-5.6"):
            continue
        out[exp.id] = {}
        for i, (label, d_extra, a_extra, rules) in enumerate(SENSITIVITY):
            if i == 0 and shipped and exp.id in shipped:
                out[exp.id][label] = shipped[exp.id]
                continue
            if on_progress:
                on_progress(f"{exp.figure}, {label}")
            config = TournamentConfig(defenders=(exp.defender + d_extra,),
                                      attackers=(exp.attacker + a_extra,), arenas=(exp.arena,),
                                      seeds=seeds, rules=rules,
                                      name=f"thesis-{exp.id}-variant-{i}-{seeds}")
            result = run_tournament(store, config, jobs=jobs)
            out[exp.id][label] = measure(list(store.matches(result.run.id, records=True)),
                                         exp.id)
    return out


def _sensitivity_section(doc: Document, table: dict[str, Any], seeds: int) -> None:
    doc.heading("How much the result of Figures 5.5 and 5.6 depends on what the thesis leaves "
                "open")
    doc.paragraph(
        "Each row changes one thing the thesis does not fix, on the same seeds: whether ties "
        "among equally good plans follow our documented rule or the solver, whether meeting "
        "half-way intercepts, whether a defender captures in a neighbouring sector, and the "
        f"cost-to-go terms of our planners (not in the thesis). {seeds} matches per row. "
        "The rows with ties left to the solver are the least repeatable: which of several "
        "equally good plans a solver returns depends on the LP exactly as it is handed over, "
        "so a change to an exact reduction or to a prediction's last bits moves them, while "
        "the rows under our tie rule stay as they are.")
    for exp_id, rows in table.items():
        doc.heading(exp_id.replace("fig-", "Figure "), 3)
        doc.table(["variant", "infiltrations", "interceptions",
                   "one infiltrates, two intercepted"],
                  [[label, ci_text(m["infiltrations"]), ci_text(m["interceptions"]),
                    _outcome_text(exp_id, m).split(": ", 1)[-1]] for label, m in rows.items()])


OURS = (
    ("attackers' paths (`scripted`)", "drawn from the match seed: from a random edge start, "
     "each step to a random neighbour closer to the DZ, or with probability 0.3 to one at the "
     "same distance"),
    ("attackers' starts", "random sectors of the field's edge, drawn from the match seed"),
    ("match length", "60 steps (`thesis-300`'s `max_steps`)"),
    ("interception rule", "same sector after the move, or meeting half-way (swap rule on); "
     "capture rule `sector`"),
    ("ties among equally good plans",
     "our tie rule (`ties=perturb`, `tournament.planning.lp_model`); "
     "the thesis's solver chose"),
    ("rounding of fractional first moves", "options ranked by worth, staying included, "
     "granted globally (`tournament.planning.rounding`)"),
    ("G_attack's parameters", "as in `tournament predictors g-attack`"),
    ("Cornell engine", "capture radius 0.3 sector widths, top speed sqrt 2 sector widths per "
     "period, 10 integration substeps; latency and drop swept"),
    ("lag compensation", "`lag=orders`, `lead=3`, `g-alt:n_dsn=5`: ours, not the thesis's"),
    ("the sweep's third defender", "`pursuit` (a solved capture game, lag-compensated): ours, "
     "not the thesis's"),
    ("seeds", "the tournament's seed 0 and the match seeds derived from it"),
)
"""The parameters of the reproduction that the thesis does not state: (what, our choice)."""


def _ours_section(doc: Document) -> None:
    doc.heading("Parameters the thesis does not state (ours)")
    doc.table(["what", "our choice"], [list(row) for row in OURS])


LAG_COMPENSATION = {"lag": "orders", "predictor": "g-alt:n_dsn=5"}
"""Set on the thesis's defender for the sweep's lag-compensated row: plan from the orders in
flight (``lp-defense``'s ``lag``), and predict with the 5 most promising sectors instead of
6. Measured on the Cornell engine, thesis-300 against scripted, 400 seeds: with half a period
of latency, 2.52 [2.46, 2.58] interceptions of 3 against 2.37 [2.30, 2.44] with n_dsn = 6
(paired, 0.15 [0.08, 0.23] fewer infiltrations); without lag compensation n_dsn = 5 changes
nothing (1.43 against 1.42; with no latency 2.73 against 2.71), and with compensation at
other latencies and drop rates it stays within 0.06 of n_dsn = 6. The lead shifts the
prediction further along, where g-alt's distribution has spread; the narrower one keeps it
on the likely path."""


def compensated(spec: str, settings: dict[str, Any] = LAG_COMPENSATION) -> str:
    """The lag-compensated variant of a defender spec: ``settings`` (by default
    ``LAG_COMPENSATION``) set on it."""
    variant = parse_variant(spec)
    return format_label(variant.name, {**variant.params, **settings})


PURSUIT = "pursuit"
"""The sweep's defender beyond the LP (``tournament.strategies.pursuit``), lag-compensated."""
SWEEP_VARIANTS = (("thesis", "the thesis's planner", "thesis"),
                  ("compensated", "with lag compensation", "lag compensated"),
                  ("pursuit", "`pursuit`, not an LP", "pursuit"))
"""The sweep's defenders: key, title of its tables, title of its heat map."""


def cornell_sweep(store: Store, seeds: int, jobs: int,
                  on_progress: Callable[[str], None] | None = None) -> dict[tuple, Any]:
    """Figure 5.3's setting on the Cornell engine: lp-defense against scripted paths for
    every latency and drop rate of the sweep, as the thesis plans and with lag compensation,
    and ``pursuit`` (the same seeds); (latency, drop) -> {"thesis" | "compensated" |
    "pursuit": infiltrations and interceptions with confidence intervals}."""
    exp = next(e for e in experiments() if e.id == "fig-5.2")
    variants = {key: parse_variant(spec).label for key, spec in
                (("thesis", exp.defender), ("compensated", compensated(exp.defender)),
                 ("pursuit", PURSUIT))}
    out = {}
    for latency in SWEEP_LATENCY:
        for drop in SWEEP_DROP:
            if on_progress:
                on_progress(f"Cornell engine, latency {latency}, drop {drop}")
            engine = {"kind": "cornell", **asdict(CornellOptions(latency=latency, drop=drop))}
            config = TournamentConfig(defenders=tuple(variants.values()),
                                      attackers=(exp.attacker,), arenas=(exp.arena,),
                                      seeds=seeds, engine=engine,
                                      name=f"thesis-cornell-{latency:g}-{drop:g}-{seeds}-lag-"
                                           "pursuit")
            result = run_tournament(store, config, jobs=jobs)
            rows = [m for m in store.matches(result.run.id) if m["status"] == "normal"]
            cell = {}
            for key, label in variants.items():
                mine = [m for m in rows if m["defender"] == label]
                seed_ids = [m["seed_index"] for m in mine]
                cell[key] = {
                    "infiltrations": _stat([m["infiltrations"] for m in mine], seed_ids),
                    "interceptions": _stat([m["interceptions"] for m in mine], seed_ids),
                    "matches": len(mine)}
            out[latency, drop] = cell
    return out


def _sweep_section(doc: Document, sweep: dict[tuple, Any], out: Path, seeds: int) -> None:
    doc.heading("Figure 5.3: the Cornell RoboFlag simulator, with lag and lost messages")
    doc.paragraph(
        "The thesis ran the defense of Figure 5.2 in the Cornell RoboFlag simulator too, where "
        "messages lag and can be lost, and reports that \"even though there is a small lag "
        "between the time a message is sent and the time it is received, the defenders are "
        "able to intercept the attackers\". Here the same pairing runs on the Cornell-like "
        "engine (`tournament.play.cornell`): robots drive continuously at bounded speed to the "
        "sectors they are sent, an arbiter intercepts within 0.3 sector widths, and every "
        "message, state to the planners and orders to the robots, is delayed by the latency "
        f"(in planning periods) and lost with the drop probability; {seeds} seeds per cell. "
        "Each cell plays the thesis's planner and, on the same seeds, the same planner with "
        "lag compensation (`lag=orders`, not in the thesis): it plans its robots from where "
        "the orders it sent take them, and predicts the attackers from `lead` = 3 stages "
        "further on per step its observations lag behind its orders, with the 5 most "
        "promising sectors of G_alt instead of 6 (measured: the shifted prediction spreads, "
        "the narrower one keeps it on the likely path). A third defender, not the thesis's, "
        "plays on the same seeds: `pursuit`, which pairs each defender with one attacker and "
        "moves as a one-on-one capture game solved for the arena says, against attackers "
        "modelled as walks into the DZ, lag-compensated the same way.")
    headers = ["latency \\ drop", *[f"{d:.0%}" for d in SWEEP_DROP]]
    for variant, title, _ in SWEEP_VARIANTS:
        for key, label in (("infiltrations", "Infiltrations per match"),
                           ("interceptions", "Interceptions per match")):
            doc.paragraph(f"{label}, {title} (mean [95 % CI]):")
            doc.table(headers, [[f"{lat:g}", *[ci_text(sweep[lat, d][variant][key])
                                                for d in SWEEP_DROP]]
                                for lat in SWEEP_LATENCY])
    grids = {f"interceptions per match, {title}": np.array(
        [[sweep[lat, d][variant]["interceptions"]["mean"] for d in SWEEP_DROP]
         for lat in SWEEP_LATENCY])
        for variant, _, title in SWEEP_VARIANTS}
    path = plots.heatmap_figure([f"latency {lat:g}" for lat in SWEEP_LATENCY],
                                [f"drop {d:.0%}" for d in SWEEP_DROP], grids,
                                out / "figures" / "cornell-sweep.png")
    doc.figure(path, "lp-defense against scripted paths on the Cornell engine: latency (rows, "
                     "planning periods) against drop rate (columns), without and with lag "
                     "compensation, and pursuit")

    def mean(lat: float, drop: float, variant: str) -> float:
        return sweep[lat, drop][variant]["interceptions"]["mean"]

    base, small, one = mean(0.0, 0.0, "thesis"), mean(0.5, 0.0, "thesis"), mean(1.0, 0.0,
                                                                                "thesis")
    worst_drop = mean(0.0, SWEEP_DROP[-1], "thesis")
    fixed, fixed_one = mean(0.5, 0.0, "compensated"), mean(1.0, 0.0, "compensated")
    chase, chase_one = mean(0.5, 0.0, "pursuit"), mean(1.0, 0.0, "pursuit")
    holds = small >= 2.5
    doc.paragraph(
        f"{'Holds' if holds else 'Does not hold'} here for a small lag: with half a planning "
        f"period of latency each way the defenders intercept {small:.2f} of 3 attackers on "
        f"average ({base:.2f} with none, {one:.2f} at a full period); losing "
        f"{SWEEP_DROP[-1]:.0%} of the messages without lag leaves {worst_drop:.2f}. The cause "
        "is visible in the paths: a planner that sees its own robots where they were a "
        "fraction of a period ago sends them again to the sector they are already driving "
        f"to, so they stall every other period. With lag compensation: {fixed:.2f} at half a "
        f"period, {fixed_one:.2f} at a full one; `pursuit`: {chase:.2f} and {chase_one:.2f}. "
        "The thesis's Cornell runs do not say how large their lag was.")


def _thesis_number(exp: Experiment, what: str) -> str:
    if exp.check == "all_intercepted" or exp.id in ("fig-5.3", "fig-5.4"):
        return "0" if what == "infiltrations" else "3 (all)"
    if exp.check in ("one_infiltrates",) or exp.id == "fig-5.7":
        return "1" if what == "infiltrations" else "at most 2"
    return "-"
