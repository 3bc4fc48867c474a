"""Match identity: a stored match is reused by any run that meets its identity, bit for bit,
and anything that can change its result plays it again."""

from __future__ import annotations

import base64
import dataclasses
import hashlib
import os
import sys
from pathlib import Path

import pytest

import tournament
from tournament import digests
from tournament.runs import identity
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import comparable, run_tournament, task_key
from tournament.runs.store import Store

ROOT = Path(__file__).resolve().parents[3]
ONE = TournamentConfig(defenders=("greedy",), attackers=("drone",), arenas=("small",), seeds=1,
                       name="one")


def rows(store: Store, run_id: int) -> dict:
    return {task_key(m): comparable(m) for m in store.matches(run_id, records=True)}


def test_a_reused_match_is_bit_identical_to_playing_it_afresh(tmp_path):
    first = TournamentConfig(defenders=("greedy", "stay"), attackers=("drone", "scripted"),
                             arenas=("small",), seeds=2, name="first")
    more = dataclasses.replace(first, defenders=("greedy", "stay", "assign"), name="more")
    with Store(tmp_path / "a.sqlite") as store:
        base = run_tournament(store, first, executor="serial")
        grown = run_tournament(store, more, executor="serial")
        assert (grown.played, grown.reused, grown.skipped) == (4, 8, 8)  # only assign's
        again = run_tournament(store, dataclasses.replace(more, name="again"),
                               executor="serial")
        assert (again.played, again.reused) == (0, 12)
        reused, originals = rows(store, grown.run.id), rows(store, base.run.id)
        sources = dict(store.db.execute("SELECT id, reused FROM matches WHERE run_id = ?",
                                        (grown.run.id,)).fetchall())
    with Store(tmp_path / "fresh.sqlite") as store:
        fresh = rows(store, run_tournament(store, more, executor="serial").run.id)
    assert reused == fresh
    assert {k: reused[k] for k in originals} == originals
    assert sum(source is not None for source in sources.values()) == 8


def _arena_copy(tmp_path: Path, **changes: str) -> str:
    text = (ROOT / "arenas" / "small.toml").read_text()
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "arena.toml"
    path.write_text(text)
    return str(path)


CHANGES = {
    "arena content": lambda tmp: {"arenas": (_arena_copy(tmp, **{"max_steps = ":
                                                                 "max_steps = 1"}),)},
    "attacker variant": lambda tmp: {"attackers": ("drone:speed=0.5",)},
    "defender variant": lambda tmp: {"defenders": ("assign:memory=4",)},
    "rules": lambda tmp: {"rules": {"capture": "adjacent"}},
    "engine": lambda tmp: {"engine": {"kind": "cornell"}},
    "engine parameters": lambda tmp: {"engine": {"kind": "cornell", "latency": 1.0}},
    "match seed": lambda tmp: {"seed": 7},
    "time limit": lambda tmp: {"time_limit": 5.0},
    "step limit": lambda tmp: {"max_steps": 3},
    "isolation": lambda tmp: {"isolation": "process"},
}


@pytest.mark.parametrize("part", sorted(CHANGES))
def test_changing_any_part_of_the_identity_plays_again(tmp_path, part):
    base = ONE
    if part == "engine parameters":
        base = dataclasses.replace(ONE, engine={"kind": "cornell"})
    if part == "defender variant":
        base = dataclasses.replace(ONE, defenders=("assign",))
    changed = dataclasses.replace(base, name="changed", **CHANGES[part](tmp_path))
    with Store(tmp_path / "p.sqlite") as store:
        assert run_tournament(store, base, executor="serial").played == 1
        result = run_tournament(store, changed, executor="serial")
    assert (result.played, result.reused) == (1, 0)


def test_the_memory_limit_of_an_isolated_strategy_is_part_of_it(tmp_path):
    base = dataclasses.replace(ONE, isolation="process")
    with Store(tmp_path / "m.sqlite") as store:
        run_tournament(store, base, executor="serial")
        result = run_tournament(store, dataclasses.replace(base, memory_limit=512, name="m"),
                                executor="serial")
    assert (result.played, result.reused) == (1, 0)


def test_a_new_tool_version_plays_again(tmp_path, monkeypatch):
    with Store(tmp_path / "v.sqlite") as store:
        run_tournament(store, ONE, executor="serial")
        monkeypatch.setattr(tournament, "__version__", "99.0")
        result = run_tournament(store, dataclasses.replace(ONE, name="v"), executor="serial")
    assert (result.played, result.reused) == (1, 0)


def test_an_edit_of_the_tools_code_plays_again(tmp_path, monkeypatch):
    # The tool's version is not changed by each fix: its code counts by digest.
    with Store(tmp_path / "c.sqlite") as store:
        run_tournament(store, ONE, executor="serial")
        monkeypatch.setattr(identity, "tool_code_digest", lambda: "edited")
        result = run_tournament(store, dataclasses.replace(ONE, name="c"), executor="serial")
    assert (result.played, result.reused) == (1, 0)


def test_the_tools_code_digest_holds_the_code_that_plays_not_the_command_line(tmp_path,
                                                                               monkeypatch):
    root = tmp_path / "tournament"
    for name in ("game/rules.py", "cli/run.py", "output/report.py", "__init__.py"):
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(f"# {name}\n")
    monkeypatch.setattr(tournament, "__file__", str(root / "__init__.py"))

    def digest() -> str:
        identity.tool_code_digest.cache_clear()
        return identity.tool_code_digest()

    try:
        first = digest()
        (root / "cli/run.py").write_text("# another command line\n")
        (root / "output/report.py").write_text("# another report\n")
        assert digest() == first
        (root / "game/rules.py").write_text("# another rule\n")
        changed = digest()
        assert changed != first
        (root / "game/rules.py").rename(root / "rules.py")  # the same file in another place
        assert digest() not in (first, changed)
    finally:
        identity.tool_code_digest.cache_clear()


def test_what_changes_no_result_is_reused(tmp_path):
    same = {"description": {"description": "another text"},
            "engine named": {"engine": {"kind": "simple"}},
            "memory limit of a strategy in the engine's process": {"memory_limit": 512}}
    with Store(tmp_path / "s.sqlite") as store:
        run_tournament(store, ONE, executor="serial")
        for i, change in enumerate(same.values()):
            result = run_tournament(store, dataclasses.replace(ONE, name=f"s{i}", **change),
                                    executor="serial")
            assert (result.played, result.reused) == (0, 1), change


def test_a_failure_of_the_tool_is_played_again(tmp_path):
    with Store(tmp_path / "f.sqlite") as store:
        run_tournament(store, ONE, executor="serial")
        store.db.execute("UPDATE matches SET status = 'worker_crash'")
        result = run_tournament(store, dataclasses.replace(ONE, name="f"), executor="serial")
    assert (result.played, result.reused) == (1, 0)


def test_a_plugin_is_versioned_by_its_distribution_else_by_its_source(tmp_path, monkeypatch):
    module = tmp_path / "league_probe_plugin.py"
    module.write_text("class Probe:\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import league_probe_plugin

    unversioned = identity.code_version(league_probe_plugin.Probe)
    assert unversioned.startswith("league_probe_plugin source ")
    module.write_text("class Probe:\n    pass  # changed\n")
    assert identity.code_version(league_probe_plugin.Probe) != unversioned
    monkeypatch.setattr(identity, "_distributions",
                        lambda: {"league_probe_plugin": ["probe-dist"]})
    monkeypatch.setattr(identity, "_install_folders", lambda: (str(tmp_path.resolve()) + "/",))
    monkeypatch.setattr(identity, "distribution_version",
                        lambda dist: {"probe-dist": "1.2"}.get(dist))
    assert identity.code_version(league_probe_plugin.Probe) == "probe-dist 1.2"
    monkeypatch.setattr(identity, "distribution_version",
                        lambda dist: {"probe-dist": "1.3"}.get(dist))
    assert identity.code_version(league_probe_plugin.Probe) == "probe-dist 1.3"
    assert identity.code_version(TournamentConfig) == f"tournament {tournament.__version__}"
    sys.modules.pop("league_probe_plugin")


def _version_now(cls: type) -> str:
    identity._sources_digest.cache_clear()  # read once a process: a command is one
    identity._installed_digest.cache_clear()
    return identity.code_version(cls)


def test_a_plugin_installed_again_from_changed_code_under_one_version_plays_again(
        tmp_path, monkeypatch):
    # pip install ./plugin (not -e) after an edit, the version left as it was
    site = tmp_path / "site"
    (site / "record_probe").mkdir(parents=True)
    info = site / "record_probe-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: record-probe\nVersion: 1.0\n")

    def install(code: str, venv: str = "one") -> None:  # as pip does: the file, its hash
        (site / "record_probe" / "__init__.py").write_text(code)
        recorded = base64.urlsafe_b64encode(hashlib.sha256(code.encode()).digest())
        (info / "RECORD").write_text(
            f"record_probe/__init__.py,sha256={recorded.rstrip(b'=').decode()},{len(code)}\n"
            "record_probe/__pycache__/__init__.cpython-311.pyc,,\n"
            # what holds the install's own paths: another venv writes other hashes
            f"../../../bin/record-probe,sha256={venv},9\nrecord_probe.pth,sha256={venv},9\n"
            "record_probe-1.0.dist-info/METADATA,,\nrecord_probe-1.0.dist-info/RECORD,,\n")

    install("class Probe:\n    pass\n")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setattr(identity, "_distributions", lambda: {"record_probe": ["record-probe"]})
    monkeypatch.setattr(identity, "_install_folders", lambda: (str(site.resolve()) + "/",))
    import record_probe

    first = _version_now(record_probe.Probe)
    assert first.startswith("record-probe 1.0, record-probe files ")
    install("class Probe:\n    pass  # changed\n")
    assert _version_now(record_probe.Probe) not in (first, "record-probe 1.0")
    install("class Probe:\n    pass\n")
    assert _version_now(record_probe.Probe) == first
    install("class Probe:\n    pass\n", venv="two")  # the same code in another venv
    assert _version_now(record_probe.Probe) == first
    sys.modules.pop("record_probe")


def test_a_plugin_served_from_its_source_tree_is_versioned_by_its_sources_too(tmp_path,
                                                                            monkeypatch):
    # pip install -e: the code can change under one version; an edit of any of its package's
    # modules plays again, and an installed copy (in site-packages) keeps the version alone
    package = tmp_path / "editable_probe"
    package.mkdir()
    (package / "__init__.py").write_text("from editable_probe.helper import Probe\n")
    (package / "helper.py").write_text("class Probe:\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(identity, "_distributions", lambda: {"editable_probe": ["probe-dist"]})
    monkeypatch.setattr(identity, "distribution_version",
                        lambda dist: {"probe-dist": "0.1"}.get(dist))
    import editable_probe

    first = _version_now(editable_probe.Probe)
    assert first.startswith("probe-dist 0.1, editable_probe source ")
    (package / "helper.py").write_text("class Probe:\n    pass  # changed\n")
    assert _version_now(editable_probe.Probe) != first
    (package / ".#helper.py").symlink_to(tmp_path / "gone")  # an editor's lock: left out
    (package / "notes.txt").write_text("not code")
    changed = _version_now(editable_probe.Probe)
    assert changed != first and changed.startswith("probe-dist 0.1, editable_probe source ")
    (package / ".#helper.py").unlink()
    assert _version_now(editable_probe.Probe) == changed
    (package / "notes.txt").write_text("a table it reads")  # its data count as its code
    assert _version_now(editable_probe.Probe) != changed
    changed = _version_now(editable_probe.Probe)
    (package / "__pycache__").mkdir(exist_ok=True)
    (package / "__pycache__" / "helper.cpython-311.pyc").write_bytes(b"compiled")
    assert _version_now(editable_probe.Probe) == changed
    monkeypatch.setattr(identity, "_install_folders", lambda: (str(tmp_path.resolve()) + "/",))
    assert _version_now(editable_probe.Probe) == "probe-dist 0.1"  # installed
    for name in ("editable_probe", "editable_probe.helper"):
        sys.modules.pop(name)


def test_a_namespace_plugin_package_is_digested_by_its_folders(tmp_path, monkeypatch):
    (tmp_path / "nsprobe" / "inner").mkdir(parents=True)  # no __init__.py: a namespace
    module = tmp_path / "nsprobe" / "inner" / "__init__.py"
    module.write_text("class Probe:\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(identity, "_distributions", lambda: {"nsprobe": ["ns-dist"]})
    monkeypatch.setattr(identity, "distribution_version", lambda dist: "2.0")
    import nsprobe.inner

    first = _version_now(nsprobe.inner.Probe)
    assert first.startswith("ns-dist 2.0, nsprobe source ")
    module.write_text("class Probe:\n    pass  # changed\n")
    assert _version_now(nsprobe.inner.Probe) not in (first, "ns-dist 2.0")
    for name in ("nsprobe", "nsprobe.inner"):
        sys.modules.pop(name)


def test_one_defender_added_to_the_default_tournament_meets_only_its_240_new_identities():
    from tournament.runs.runner import config_identities, key_identity, match_keys

    default = TournamentConfig()
    grown = dataclasses.replace(default, defenders=(*default.defenders, "pursuit"))
    made = config_identities(default), config_identities(grown)
    stored = {key_identity(default, key, made[0]) for key in match_keys(default)}
    new = [key_identity(grown, key, made[1]) for key in match_keys(grown)]
    assert (len(stored), sum(i not in stored for i in new)) == (960, 240)


SPOOF = '''from tournament import Strategy, Team, hookimpl


class Probe(Strategy):
    """Stays where it is{edit}."""

    name = "spoofing-probe"
    teams = (Team.DEFENDER,)

    def step(self, obs):
        return obs.own


Probe.__module__ = "tournament.strategies.lp"  # claims to be the tool's own


@hookimpl
def register_strategies(register):
    register(Probe)
'''


def _spoof_version(path: Path, edit: str, monkeypatch) -> str:
    from tournament.plugins import manager
    from tournament.plugins.manager import strategy_registry

    path.write_text(SPOOF.format(edit=edit))
    sys.modules.pop(path.stem, None)
    monkeypatch.setattr(manager, "_pm", None)
    identity._installed_digest.cache_clear()
    part = identity.strategy_part(strategy_registry(), "spoofing-probe", None, "none", 0)
    sys.modules.pop(path.stem, None)
    return part["code"]


def test_a_plugin_class_that_claims_the_tools_module_is_versioned_by_its_plugin(tmp_path,
                                                                                monkeypatch):
    # A class's __module__ is its own word: one from a plugin that names a module of the tool
    # takes its plugin's version, and an edit of the plugin plays its matches again.
    path = tmp_path / "spoofing_probe_plugin.py"
    monkeypatch.setenv("TOURNAMENT_PLUGINS", str(path))
    first = _spoof_version(path, "", monkeypatch)
    assert first.startswith("plugin, source ")
    edited = _spoof_version(path, " (edited)", monkeypatch)
    assert edited not in (first, f"tournament {tournament.__version__}")
    assert _spoof_version(path, "", monkeypatch) == first
    monkeypatch.undo()
    from tournament.plugins import manager

    manager._pm = None


def test_a_package_past_what_is_read_counts_by_size_and_time(tmp_path, monkeypatch):
    # the files past MOST_DIGESTED bytes (path order) by size and time of change alone
    package = tmp_path / "shard_probe"
    package.mkdir()
    (package / "__init__.py").write_text("class Probe:\n    pass\n")
    shard = package / "z-shard.bin"
    shard.write_bytes(b"a" * 100)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(digests, "MOST_DIGESTED", 50)
    monkeypatch.setattr(identity, "_distributions", lambda: {"shard_probe": ["shard-dist"]})
    monkeypatch.setattr(identity, "distribution_version", lambda dist: "1.0")
    import shard_probe

    first = _version_now(shard_probe.Probe)
    stamp = shard.stat()
    shard.write_bytes(b"b" * 100)  # the same size, its time of change put back
    os.utime(shard, ns=(stamp.st_atime_ns, stamp.st_mtime_ns))
    assert _version_now(shard_probe.Probe) == first
    shard.write_bytes(b"b" * 101)
    assert _version_now(shard_probe.Probe) != first
    sys.modules.pop("shard_probe")


MASKED_PACKAGE_PLUGIN = '''
"""A package's plugin module whose class names a module not its own and plays by a sibling."""
from tournament import Strategy, Team, hookimpl

from masked_pkg import helper


class Probe(Strategy):
    """Moves as its helper says."""

    name = "masked-pkg-probe"
    teams = (Team.DEFENDER,)

    def step(self, obs):
        return helper.move(obs)


Probe.__module__ = {module!r}


@hookimpl
def register_strategies(register):
    register(Probe)


__name__ = {renamed!r}  # the module's own word, as its class's is
'''


def _masked_package_code(helper: Path, edit: str, monkeypatch) -> str:
    from tournament.plugins import manager

    helper.write_text(f"def move(obs):\n    return obs.own  # stays{edit}\n")
    for name in [m for m in sys.modules if m.startswith("masked_pkg")]:
        sys.modules.pop(name)
    monkeypatch.setattr(manager, "_pm", None)
    identity._installed_digest.cache_clear()
    identity._sources_digest.cache_clear()
    return identity.strategy_part(manager.strategy_registry(), "masked-pkg-probe", None,
                                  "none", 0)["code"]


@pytest.mark.parametrize(("module", "renamed"), [
    ("numpy", "masked_pkg.plugin"), ("no_such_module_anywhere", "masked_pkg.plugin"),
    ("numpy", "tournament.masked"), ("numpy", "")])
def test_a_package_plugin_whose_class_names_another_module_is_versioned_by_its_package(
        module, renamed, tmp_path, monkeypatch):
    # The class's __module__ is its word, and so is its module's __name__; the name the tool
    # imported the plugin module by is not: an edit of a sibling module that plays plays again.
    package = tmp_path / "masked_pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "plugin.py").write_text(MASKED_PACKAGE_PLUGIN.format(module=module,
                                                                    renamed=renamed))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("TOURNAMENT_PLUGINS", "masked_pkg.plugin")
    helper = package / "helper.py"
    first = _masked_package_code(helper, "", monkeypatch)
    assert "package masked_pkg source " in first
    assert _masked_package_code(helper, " (edited)", monkeypatch) != first
    assert _masked_package_code(helper, "", monkeypatch) == first
    for name in [m for m in sys.modules if m.startswith("masked_pkg")]:
        sys.modules.pop(name)
    monkeypatch.undo()
    from tournament.plugins import manager

    manager._pm = None


def test_a_policy_owns_the_user_code_it_plays_and_the_tools_strategies_the_tools():
    # The league pools only strategies of the same owners: a policy runs code its spec
    # names, so it is never one with the tool's strategies, nor with another policy's code.
    from tournament.game.team import Team
    from tournament.plugins.manager import strategy_registry

    registry = strategy_registry()

    def owners(spec: str) -> tuple[str, ...]:
        return identity.code_owners(registry, spec, Team.DEFENDER)

    assert owners("assign") == owners("greedy") == owners("assign:cover=2")
    policies = [owners(f'policy:policy="{name}.py:act"') for name in ("first", "second")]
    assert owners("assign") not in policies
    assert policies[0] != policies[1]


def test_an_entry_points_plugin_package_is_the_one_its_entry_point_names(tmp_path, monkeypatch):
    # pluggy registers an entry point's module under the entry point's name: the package is
    # read from the entry point, not from the name the module gives itself.
    import types

    info = tmp_path / "masked_ep-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: masked-ep\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[tournament]\nmasked = masked_ep_pkg.plugin\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(sys.modules, "masked_ep_pkg", types.ModuleType("masked_ep_pkg"))
    sys.modules["masked_ep_pkg"].__path__ = [str(tmp_path / "masked_ep_pkg")]  # a package
    identity._entry_point_modules.cache_clear()
    renamed = types.ModuleType("tournament.masked")
    assert identity._plugin_packages("masked", renamed) == ["masked_ep_pkg"]
    assert identity._plugin_packages("other", renamed) == []
    identity._entry_point_modules.cache_clear()


SIBLING_PLUGIN = """
from tournament import Team, hookimpl

from sibling_probe_base import Base
from sibling_probe_helper import move

import sibling_probe_deep


def _relay(own):
    return sibling_probe_deep.move(own)


class Probe(Base):
    \"\"\"Plays by what it inherits and by a helper it calls by name.\"\"\"

    name = "sibling-probe"
    teams = (Team.DEFENDER,)

    def step(self, obs):
        return _relay(move(super().step(obs)))


@hookimpl
def register_strategies(register):
    register(Probe)
"""


def _sibling_code(tmp_path: Path, edited: str, monkeypatch) -> str:
    from tournament.plugins import manager

    for name in ("base", "helper", "deep"):
        (tmp_path / f"sibling_probe_{name}.py").write_text(
            "from tournament import Strategy\n\n\nclass Base(Strategy):\n"
            "    def step(self, obs):\n        return obs.own\n" if name == "base" else
            "def move(own):\n    return own\n")
        if name == edited:
            with open(tmp_path / f"sibling_probe_{name}.py", "a") as file:
                file.write("# edited\n")
    for name in [m for m in sys.modules if m.startswith("sibling_probe")]:
        sys.modules.pop(name)
    monkeypatch.setattr(manager, "_pm", None)
    return identity.strategy_part(manager.strategy_registry(), "sibling-probe", None,
                                  "none", 0)["code"]


@pytest.mark.parametrize("edited", ["base", "helper", "deep"])
def test_an_edit_of_a_module_beside_a_plugin_that_its_class_plays_by_plays_again(
        edited, tmp_path, monkeypatch):
    # Not a package, not installed: a module on the path it inherits from, one whose
    # function it calls by name, or one a function of its module calls (``deep``), is its
    # code as much as its own file is.
    (tmp_path / "sibling_probe_plugin.py").write_text(SIBLING_PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("TOURNAMENT_PLUGINS", "sibling_probe_plugin")
    first = _sibling_code(tmp_path, "", monkeypatch)
    assert _sibling_code(tmp_path, edited, monkeypatch) != first
    assert _sibling_code(tmp_path, "", monkeypatch) == first
    for name in [m for m in sys.modules if m.startswith("sibling_probe")]:
        sys.modules.pop(name)
    monkeypatch.undo()
    from tournament.plugins import manager

    manager._pm = None


def test_a_trees_digest_counts_sourceless_modules_and_hidden_files_not_caches(tmp_path):
    tree = tmp_path / "tree_probe"
    for name in ("__init__.py", "core.pyc", ".table", "__pycache__/core.cpython-311.pyc",
                 ".git/objects/ab", ".pytest_cache/v/cache"):
        (tree / name).parent.mkdir(parents=True, exist_ok=True)
        (tree / name).write_bytes(b"first")
    first = digests.tree_digest((tree,))
    for name in ("__pycache__/core.cpython-311.pyc", ".git/objects/ab", ".pytest_cache/v/cache"):
        (tree / name).write_bytes(b"changed as tools run")
    assert digests.tree_digest((tree,)) == first
    seen = {first}
    for name in ("core.pyc", ".table"):
        (tree / name).write_bytes(b"changed")
        assert digests.tree_digest((tree,)) not in seen, name
        seen.add(digests.tree_digest((tree,)))


SHAPES_PLUGIN = """
import functools
import types

from tournament import Strategy, Team, hookimpl

import shapes_probe_prop
import shapes_probe_part
import shapes_probe_cache


def _closed():
    import shapes_probe_closure
    def inner(obs):
        return shapes_probe_closure.move(obs)
    return inner


class Odd:
    __module__ = ["not", "a", "name"]


class Loud:
    def __getattr__(self, name):
        raise SystemExit(f"the tool looked up {name} through the plugin's own code")

    def __call__(self):
        pass


ODD = Odd()
PATHLIKE = types.ModuleType("pathlike_probe")
PATHLIKE.__file__ = __import__("pathlib").Path("/nowhere.py")


class Probe(Strategy):
    'Plays by helpers reached in every shape.'

    name = "shapes-probe"
    teams = (Team.DEFENDER,)
    partial_move = functools.partial(shapes_probe_part.move)
    loud = Loud()
    table = {"moves": [Loud()]}
    closed = staticmethod(_closed())

    @property
    def mover(self):
        return shapes_probe_prop.move

    @functools.cache
    def cached(self):
        return shapes_probe_cache.move

    def step(self, obs):
        ODD, PATHLIKE
        return self.closed(obs)


@hookimpl
def register_strategies(register):
    register(Probe)
"""


@pytest.mark.parametrize("edited", ["prop", "part", "cache", "closure"])
def test_a_helper_reached_by_a_property_a_partial_a_cache_or_a_closure_counts(
        edited, tmp_path, monkeypatch):
    from tournament.plugins import manager

    (tmp_path / "shapes_probe_plugin.py").write_text(SHAPES_PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("TOURNAMENT_PLUGINS", "shapes_probe_plugin")

    def code(edit: str) -> str:
        for name in ("prop", "part", "cache", "closure"):
            (tmp_path / f"shapes_probe_{name}.py").write_text(
                "def move(obs):\n    return obs.own\n" + ("# edited\n" if name == edit else ""))
        for module in [m for m in sys.modules if m.startswith(("shapes_probe", "pathlike"))]:
            sys.modules.pop(module)
        monkeypatch.setattr(manager, "_pm", None)
        return identity.strategy_part(manager.strategy_registry(), "shapes-probe", None,
                                      "none", 0)["code"]

    try:
        first = code("")  # odd globals (an unhashable __module__, a Path __file__, an object
        # whose every attribute is its own code's) are passed, none of their code run
        assert code(edited) != first
        assert code("") == first
    finally:
        for module in [m for m in sys.modules if m.startswith(("shapes_probe", "pathlike"))]:
            sys.modules.pop(module)
        monkeypatch.undo()
        manager._pm = None
