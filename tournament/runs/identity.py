"""Match identity: a digest of everything that can change a match's result, so that a match
stored once, in any run of a database, is never played again.

A match's identity holds the arena's content digest (geometry, setup, rules after the
tournament's overrides, its engine and step limit), both variants' labels as the registry
writes them, the code that plays each (the tool's version, the digest of its code that
plays (``tournament.digests``) and the versions of the libraries that solve its LPs; for a
plugin, its distribution's version and the digest of the files it installed, with the
digest of its package's sources where they lie outside site-packages (an editable install),
or the digest of its source file where it is not installed, and the files of its class's
lineage: the classes it inherits from and the modules its functions name), where each
plays (in the engine's process or one of its own) and with how much memory, the
tournament's rule overrides, engine, time limit and step limit, and the match seed.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import inspect
import json
import os
import sys
import sysconfig
import types
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

import tournament
from tournament.choices import MATCH_BUDGET
from tournament.digests import (
    SOLVER_DISTRIBUTIONS,
    distribution_version,
    tool_code_digest,
    tree_digest,
)
from tournament.game.engine_options import engine_from_spec
from tournament.game.team import Team
from tournament.play.seats import BUILTIN_PLUGIN
from tournament.plugins.manager import (
    ENTRY_POINT_GROUP,
    get_plugin_manager,
    plugin_distributions,
)
from tournament.plugins.registry import named_files
from tournament.variant import parse_variant

IDENTITY_FORMAT = 3
"""Bumped when what goes into an identity changes (every stored match then plays again).
2: a match's digest joins its parts' digests; also the first after the forfeit rule, so
matches scored before it are not reused. 3: the tool's own code counts by its digest
(``tool_code_digest``), not by its version alone."""

@cache
def _distributions() -> Mapping[str, list[str]]:
    return importlib.metadata.packages_distributions()


def tool_version() -> dict[str, str | None]:
    """The tool's version, the digest of its code that plays (its version is not changed by
    each fix), and the versions of the libraries that compute its plans."""
    return {"tournament": tournament.__version__, "code": tool_code_digest(),
            **{dist: distribution_version(dist) for dist in SOLVER_DISTRIBUTIONS}}


def _file_digest(path: str | None) -> str | None:
    if not path:
        return None
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except OSError:
        return None


@cache
def _install_folders() -> tuple[str, ...]:
    """Where this interpreter installs packages (site-packages, the user's too), each ending in
    a path separator."""
    import site
    import sysconfig

    paths = {sysconfig.get_paths()[key] for key in ("purelib", "platlib")}
    paths.update(getattr(site, "getsitepackages", list)())
    if site.ENABLE_USER_SITE:
        paths.add(site.getusersitepackages())
    return tuple(os.path.join(os.path.realpath(p), "") for p in paths)


def _source_folders(top: str) -> list[Path]:
    """The folders (or the one file) of top-level package or module ``top`` that lie outside
    the install folders: a source tree an editable install (``pip install -e``) or a path
    entry serves, whose code can change under one version. Empty for an installed copy."""
    module = sys.modules.get(top)
    if module is None:
        return []
    file = getattr(module, "__file__", None)
    if file and Path(file).name != "__init__.py":
        places = [Path(file)]
    else:  # a package, or a namespace package (its __path__ only)
        places = [Path(p) for p in getattr(module, "__path__", ())]
    return [p for p in places
            if not os.path.realpath(p).startswith(_install_folders())]


@cache
def _sources_digest(top: str) -> str | None:
    """The digest of the files of ``top`` where they lie in a source tree
    (``_source_folders``, ``tree_digest``), or None."""
    places = _source_folders(top)
    return tree_digest(tuple(places)) if places else None


@cache
def _installed_digest(dist: str) -> str | None:
    """The digest of an installed distribution's files as its RECORD lists them, every
    package and module it installed (one that registers a plugin may import another): each
    path with the hash recorded for it (by content where none is), compiled caches left out
    (and the rest it installed: metadata, scripts and ``.pth`` files hold the install's own
    paths). Installed again from changed code under one version, it differs. None where the
    installer kept no RECORD."""
    try:
        files = importlib.metadata.distribution(dist).files or []
    except (importlib.metadata.PackageNotFoundError, OSError, ValueError):
        return None
    digest, counted = hashlib.sha256(), 0
    for file in sorted(files, key=str):
        parts = file.parts
        if not parts or parts[0] == ".." or parts[0].endswith((".dist-info", ".egg-info")) \
                or file.suffix == ".pth" or "__pycache__" in parts:
            continue
        value = file.hash.value if file.hash else _file_digest(str(file.locate()))
        digest.update(f"{file}\0{value}\0".encode())
        counted += 1
    return digest.hexdigest()[:16] if counted else None


def _plugin_version(plugin: str, cls: type) -> str:
    """The version of a plugin's code as its plugin manager knows it: the distribution it was
    installed by (an entry point's), the digest of the module registered and of each source
    file of the class's lineage (``_lineage_files``), and the version of each package those
    come from (``_plugin_packages``, ``_package_version``)."""
    parts = ["plugin"]  # not its name: a file's may be written more ways than one
    if dist := plugin_distributions().get(plugin):
        parts.append(dist)
    module = get_plugin_manager().get_plugin(plugin)
    lineage = _lineage_files(cls)  # once a class: which files, not what they hold
    files = [getattr(module, "__file__", None), *(f for f in lineage if _source_file(f))]
    digests = [d for d in dict.fromkeys(map(_file_digest, files)) if d]
    parts.append(f"source {' '.join(digests)}" if digests else "(unversioned)")
    tops = [*_plugin_packages(plugin, module), *(
        top for file in lineage if (top := _top_of(file)) is not None)]
    for top in dict.fromkeys(tops):
        parts += _package_version(top)
    return ", ".join(parts)


LINEAGE_LIMIT = 20_000
"""Objects the lineage of one plugin class reads at most (a bound, not a size it meets)."""


@cache
def _lineage_files(cls: type) -> list[str]:
    """The files a plugin class's play comes from, but the tool's and the standard
    library's: of every class it inherits from, its module and its functions (methods,
    static and class methods, properties, wrapped and partial functions, and those in lists,
    tuples and dicts it holds), and, followed through every function and class of a source
    tree (not of an installed package, which counts by its distribution's files) those
    reach, the modules of what they name as globals or hold in their closures: a helper
    module beside it, imported or called by name, however deep. Read without running any of
    the plugin's code (no attribute is looked up through its own methods)."""
    files: set[str] = set()
    seen: set[int] = set()
    todo: list[Any] = [cls]
    while todo and len(seen) < LINEAGE_LIMIT:
        value = todo.pop()
        if id(value) in seen:
            continue
        seen.add(id(value))
        if issubclass(type(value), type):
            for base in _TYPE_MRO.__get__(value):
                own = _TYPE_DICT.__get__(base)
                files.add(_module_file(own.get("__module__")))
                todo += [v for k, v in own.items() if k not in ("__dict__", "__weakref__")]
            continue
        for fn in _functions_in(value):
            file = fn.__code__.co_filename
            files.add(file)
            if not (_outside_tool(file) and _source_file(file)):
                continue  # the tool's, the standard library's, an installed package's
            held = [fn.__globals__.get(n) for n in _global_names(fn.__code__)]
            held += [_cell(c) for c in fn.__closure__ or ()]
            for h in held:
                if issubclass(type(h), types.ModuleType):
                    files.add(_file_of(h))
                elif issubclass(type(h), type):
                    todo.append(h)
                elif found := _functions_in(h):
                    todo += found
    return sorted(f for f in files if f and _outside_tool(f))


_TYPE_MRO: Any = vars(type)["__mro__"]
_TYPE_DICT: Any = vars(type)["__dict__"]
_MODULE_DICT: Any = vars(types.ModuleType)["__dict__"]
"""The C-level readers of a class's lineage and namespace and of a module's namespace: no
metaclass or module subclass of a plugin's runs as they are read."""


def _cell(cell: Any) -> Any:
    """A closure cell's contents (None for an empty one)."""
    try:
        return cell.cell_contents
    except ValueError:
        return None


def _static(value: Any, name: str, default: Any) -> Any:
    """``value``'s attribute ``name`` as stored, none of its code run (no ``__getattr__``,
    property or metaclass), or ``default``."""
    try:
        return inspect.getattr_static(value, name, default)
    except Exception:  # an object too odd to read: nothing of it counts
        return default


def _functions_in(value: Any, depth: int = 0) -> list[Any]:
    """The plain functions a class attribute runs: a method, a static or class method's, a
    property's, a wrapped (``functools.cache``) or partial function's, those in a list,
    tuple or dict it holds (two levels)."""
    kind = type(value)
    if kind in (staticmethod, classmethod):
        return _functions_in(value.__func__, depth)
    if kind is property:
        return [f for part in (value.fget, value.fset, value.fdel) if part is not None
                for f in _functions_in(part, depth)]
    if kind is functools.partial:
        return _functions_in(value.func, depth)
    if kind in (list, tuple, dict) and depth < 2:
        items = value.values() if kind is dict else value
        return [f for item in list(items)[:256] for f in _functions_in(item, depth + 1)]
    if kind is types.FunctionType:
        return [value]
    wrapped = _static(value, "__wrapped__", None)  # functools.cache, wraps: stored, not run
    return _functions_in(wrapped, depth) if wrapped is not None and depth < 4 else []


def _module_file(name: Any) -> str:
    """The file of the module called ``name`` (``_file_of``), or ""."""
    module = sys.modules.get(name) if type(name) is str else None
    return _file_of(module) if module is not None and issubclass(
        type(module), types.ModuleType) else ""


def _file_of(module: types.ModuleType) -> str:
    """A module's own ``__file__`` where it is a text, else ""."""
    file = _MODULE_DICT.__get__(module).get("__file__")
    return file if type(file) is str else ""


def _global_names(code: Any) -> set[str]:
    """The names a code object and those nested in it (comprehensions, lambdas) look up."""
    names = set(code.co_names)
    for const in code.co_consts:
        if inspect.iscode(const):
            names |= _global_names(const)
    return names


@cache
def _outside_tool(path: str) -> bool:
    """Whether a file exists and is none of the tool's nor the standard library's."""
    real = os.path.realpath(path)
    tool = os.path.join(os.path.realpath(Path(tournament.__file__).parent.parent), "")
    std = tuple(os.path.join(os.path.realpath(sysconfig.get_paths()[k]), "")
                for k in ("stdlib", "platstdlib"))
    if not os.path.isfile(real) or (real.startswith(std) and not real.startswith(
            _install_folders())):
        return False
    return not (real.startswith(tool) and Path(real).relative_to(tool).parts[0] in (
        "tournament", "strategies", "arenas"))


def _source_file(path: str) -> bool:
    """Whether a file lies outside the install folders (an installed package's counts by
    its distribution's files)."""
    return not os.path.realpath(path).startswith(_install_folders())


def _top_of(file: str) -> str | None:
    """The top-level package, or module, a module file was imported as (a single-module
    distribution's too), where one is."""
    if (top := _package_of(file)) is not None:
        return top
    real = Path(os.path.realpath(file))
    folder = os.path.join(str(real.parent), "")
    return real.stem if real.suffix in (".py", ".pyc") and folder in _install_folders() \
        else None


def _package_of(file: str) -> str | None:
    """The top-level package a module file was imported from, where one is."""
    real = os.path.realpath(file)
    for name, module in list(sys.modules.items()):
        if "." in name or not hasattr(module, "__path__"):
            continue
        for folder in getattr(module, "__path__", ()):
            if real.startswith(os.path.join(os.path.realpath(folder), "")):
                return None if name == "tournament" else name
    return None


@cache
def _entry_point_modules(plugin: str) -> tuple[str, ...]:
    """The modules the entry points called ``plugin`` of the tool's group name."""
    try:
        found = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP, name=plugin)
    except (OSError, ValueError):
        return ()
    return tuple(sorted({ep.module for ep in found}))


def _plugin_packages(plugin: str, module: Any) -> list[str]:
    """The top-level packages a registered plugin module comes from: by the names the tool
    imported it by (its entry point's module, or the module ``$TOURNAMENT_PLUGINS`` names:
    its registered name), and by the name the module gives itself (which it may change as it
    is imported, so it only adds)."""
    names = [*_entry_point_modules(plugin), plugin, str(getattr(module, "__name__", "") or "")]
    tops = dict.fromkeys(n.partition(".")[0] for n in names if not n.endswith(".py"))
    return [t for t in tops if t not in ("", "tournament")
            and hasattr(sys.modules.get(t), "__path__")]


def _package_version(top: str) -> list[str]:
    """The version of package ``top`` a registered plugin module belongs to
    (``_plugin_packages``): the digest of its sources where they lie outside the install
    folders, else of the files its distributions installed."""
    if digest := _sources_digest(top):
        return [f"package {top} source {digest}"]
    return [f"package {top} files {digest}" for d in sorted(set(_distributions().get(top, ())))
            if (digest := _installed_digest(d))]


def code_version(cls: type, plugin: str | None = None) -> str:
    """The version of the code a strategy class comes from: ``tournament VERSION`` for the
    tool's own, ``DIST VERSION`` for an installed plugin (found through
    ``importlib.metadata.packages_distributions``) with the digest of the files its RECORD
    lists (reinstalled from changed code under one version, it plays again); served from a
    source tree, as an editable install is, with the digest of its package's sources too, so
    that an edit plays again under one version; else the digest of
    its module's source file (a plugin module on the path but not installed: an edit of it
    plays again). ``plugin``: the plugin that registered it, if not the tool's own: then the
    digests of its registered module and of the files the class's functions come from count
    too, and a class that names one of the tool's modules has them alone."""
    module = getattr(cls, "__module__", "") or ""
    top = module.partition(".")[0]
    if top == "tournament":  # a class's word: from another plugin, its plugin's version
        return f"tournament {tournament.__version__}" if plugin is None else \
            _plugin_version(plugin, cls)
    claimed = _claimed_version(cls, module, top)
    # what the class says of its module is its word: its plugin's own files count too
    return claimed if plugin is None else f"{claimed}, {_plugin_version(plugin, cls)}"


def _claimed_version(cls: type, module: str, top: str) -> str:
    """``code_version`` by the module the class names."""
    dists = sorted(set(_distributions().get(top, ())))
    found = {d: v for d in dists if (v := distribution_version(d)) is not None}
    versions = [f"{d} {v}" for d, v in found.items()]
    own = set(_distributions().get("tournament", ()))  # the built-ins' distribution
    if versions and not own & set(dists):
        versions += [f"{d} files {digest}" for d in found
                     if (digest := _installed_digest(d))]
        if digest := _sources_digest(top):
            versions.append(f"{top} source {digest}")
    if versions:
        return ", ".join(versions)
    try:
        source = inspect.getsourcefile(cls) or getattr(sys.modules.get(module), "__file__", None)
    except TypeError:
        source = None
    digest = _file_digest(source)
    claimed = f"{module} source {digest}" if digest else f"{module} (unversioned)"
    # a package on the path, not installed: its other modules (and data) play too
    package = hasattr(sys.modules.get(top), "__path__") and _sources_digest(top)
    return f"{claimed}, {top} source {package}" if package else claimed


def files_in(params: dict[str, Any]) -> dict[str, str]:
    """The digest of each parameter value that names an existing file (a policy's weights),
    or code as ``FILE.py:NAME`` or ``MODULE:NAME`` (a policy's): its content is part of what
    plays. A module is found on the path without importing it; one installed counts by its
    distribution's version and the files it installed."""
    out = {}
    for key, value in params.items():
        if not isinstance(value, str) or not ("/" in value or "." in value or ":" in value):
            continue
        if Path(value).is_file():
            out[key] = _file_digest(value) or ""
        elif ":" in value and (code := _code_digest(value.rsplit(":", 1)[0])):
            out[key] = code
    return out


@cache
def _code_digest(name: str) -> str | None:
    """The digest of the code a ``FILE.py`` or a ``MODULE`` (its top-level package) names,
    or None where it names none."""
    if Path(name).is_file():
        return _file_digest(name)
    found = named_files(name) if len(name) < 4096 else []
    if not found:
        return None
    top = name.partition(".")[0]
    place = Path(found[0])
    if not os.path.realpath(place).startswith(_install_folders()):
        return f"{top} source {tree_digest((place,))}"
    found_dists = [(d, v) for d in sorted(set(_distributions().get(top, ())))
                   if (v := distribution_version(d)) is not None]
    return ", ".join([f"{d} {v}" for d, v in found_dists]
                     + [f"{d} files {digest}" for d, _ in found_dists
                        if (digest := _installed_digest(d))]) or f"{top} installed"


def strategy_part(registry: Any, spec: str, team: Any, isolation: str,
                  memory_limit: int) -> dict[str, Any]:
    """What a strategy brings to the identity of each match it plays: its label as the
    registry writes it, the version of its code, and where it plays (and with how much
    memory, when that is in a process of its own)."""
    recipe = registry.recipe(spec, team)
    variant = parse_variant(spec)
    entry = registry.entry(variant.name)
    isolated = recipe.isolated(isolation)
    plugin = None if entry.plugin == BUILTIN_PLUGIN else entry.plugin
    part = {"label": recipe.label, "code": code_version(entry.obj, plugin),
            "files": files_in(variant.params),
            "isolated": isolated, "memory_limit": memory_limit if isolated else None}
    if parts := registry.parts_named(recipe.label):  # a plugin predictor it names
        part["parts"] = {e.name: code_version(e.obj, e.plugin) for e in parts}
    return part


def code_owners(registry: Any, spec: str, team: Any) -> tuple[str, ...]:
    """Whose code a variant plays, for the league's pooling of strategies that play alike:
    ``builtin`` for the tool's own; any other variant owns its code alone, as its label names
    it (a plugin's strategy, one with a plugin predictor, one that runs user code its spec
    names: ``policy``), so that no such variant is ever pooled with another, not even with a
    sibling of the same plugin (which could copy it on the seeds the league checks)."""
    label = registry.recipe(spec, team).label
    entry = registry.entry(parse_variant(spec).name)
    owners = {entry.plugin, *(e.plugin for e in registry.parts_named(label))}
    if owners != {BUILTIN_PLUGIN} or getattr(entry.obj, "runs_user_code", False):
        owners.add(f"code of {label}")
    return tuple(sorted(owners))


def base_part(config: Any) -> dict[str, Any]:
    """What every match of a configuration shares: the identity's format, the tool's
    versions, the rule overrides, time limit and step limit."""
    return {"format": IDENTITY_FORMAT, "tool": tool_version(), "rules": dict(config.rules),
            "time_limit": config.time_limit, "max_steps": config.max_steps,
            **({"match_budget": config.match_budget}
               if config.match_budget != MATCH_BUDGET else {})}


def arena_part(arena: Any, engine: Any) -> str:
    """What an arena brings: its content digest (rules applied) and the engine its matches
    play on, with every parameter (the tournament's, else the arena's own)."""
    kind, params = engine_from_spec(engine if engine is not None else (arena.engine or None))
    return digest_of(arena.digest, kind, params)


def digest_of(*parts: Any) -> str:
    """The digest of JSON-ready parts (32 hex digits)."""
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


class Identities:
    """The identities of a configuration's matches, each part computed once (``arena``:
    the arena of a spec, the configuration's rules applied)."""

    def __init__(self, config: Any, registry: Any, arena: Any) -> None:
        self.base = digest_of(base_part(config))
        self.arenas = {spec: arena_part(arena(spec), config.engine) for spec in config.arenas}
        self.strategies = {}
        self.owners: dict[tuple[str, str], tuple[str, ...]] = {}
        """Per (team, spec): the plugins whose code it plays (``code_owners``)."""
        for team, specs in ((Team.DEFENDER, config.defenders), (Team.ATTACKER, config.attackers)):
            for spec in specs:
                self.strategies[(team.value, spec)] = digest_of(strategy_part(
                    registry, spec, team, config.isolation, config.memory_limit))
                self.owners[(team.value, spec)] = code_owners(registry, spec, team)

    def of(self, arena: str, defender: str, attacker: str, seed: int) -> str:
        """The identity of one match (its parts are digests already: joined, not dumped)."""
        text = (f"{self.base}|{self.arenas[arena]}|{self.strategies[('defender', defender)]}|"
                f"{self.strategies[('attacker', attacker)]}|{int(seed)}")
        return hashlib.sha256(text.encode()).hexdigest()[:32]
