"""The package installs the way users install it: the sdist and the wheel hold every module and
data file, and the wheel, installed into a fresh virtual environment, runs.

Deselect with ``-m "not packaging"`` (it builds, and installs the dependencies from pip's cache).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

from tests.test_guide import FOLDER, blocks

pytestmark = pytest.mark.packaging

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "setup.py", "README.md", "CHANGELOG.md", "tournament",
           "strategies", "arenas")
"""What a build reads: copied out of the checkout, so building writes nothing into it."""
INSTALLED_AS = {"tournament": "tournament", "strategies": "tournament/strategies",
                "arenas": "tournament/arenas"}
"""Each folder of the tree and where its files install (pyproject's package-dir)."""


def tree_files() -> dict[str, str]:
    """Every module and data file of the package folders: path in the tree -> in the wheel."""
    out = {}
    for folder, target in INSTALLED_AS.items():
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
                rel = path.relative_to(ROOT / folder).as_posix()
                out[f"{folder}/{rel}"] = f"{target}/{rel}"
    return out


def _run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
    result = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=600,
                            **kwargs)
    shown = f"{' '.join(cmd)}\n{result.stdout[-2000:]}\n{result.stderr[-3000:]}"
    assert result.returncode == 0, shown
    return result


@pytest.fixture(scope="module")
def dists(tmp_path_factory) -> dict[str, Path]:
    """The sdist and the wheel (built from the sdist, as ``python -m build`` does)."""
    pytest.importorskip("build", reason="the test extra installs 'build'")
    work = tmp_path_factory.mktemp("dist")
    src = work / "src"
    src.mkdir()
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        elif path.exists():
            shutil.copy2(path, src / name)
    _run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(work / "out"),
          str(src)], cwd=work)
    (sdist,) = (work / "out").glob("*.tar.gz")
    (wheel,) = (work / "out").glob("*.whl")
    return {"sdist": sdist, "wheel": wheel}


def test_the_tree_has_what_the_wheel_must_hold():
    files = tree_files()
    assert "tournament/cli/__init__.py" in files and "tournament/rl/env.py" in files
    assert "arenas/thesis-300.toml" in files and "tournament/py.typed" in files


def test_the_wheel_holds_every_module_and_data_file(dists):
    with zipfile.ZipFile(dists["wheel"]) as wheel:
        names = set(wheel.namelist())
        (entry_points,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
        entry_points = wheel.read(entry_points).decode()
    missing = sorted(src for src, dest in tree_files().items() if dest not in names)
    assert not missing, f"not in the wheel: {missing}"
    assert "tournament = tournament.cli:entry" in entry_points
    assert "[gymnasium.envs]\ntournament = tournament.rl:register_envs" in entry_points


def test_the_sdist_holds_every_module_and_data_file(dists):
    with tarfile.open(dists["sdist"]) as sdist:
        names = {name.split("/", 1)[1] for name in sdist.getnames() if "/" in name}
    missing = sorted(src for src in tree_files() if src not in names)
    assert not missing, f"not in the sdist: {missing}"
    assert {"pyproject.toml", "setup.py", "README.md"} <= names


SMOKE_CONFIG = """\
name = "smoke"
seeds = 1
arenas = ["small"]
defenders = ["greedy", "stay"]
attackers = ["drone"]
"""

RL_SMOKE = """\
import gymnasium
env = gymnasium.make("tournament.rl:tournament/RoboFlagTeam-v0", arena="small")
obs, _ = env.reset(seed=1)
done, steps = False, 0
while not done:
    obs, reward, terminated, truncated, _ = env.step(obs["action_mask"].argmax(axis=1))
    done, steps = terminated or truncated, steps + 1
print(steps)
"""


def test_the_wheel_installed_in_a_fresh_venv_runs(dists, tmp_path):
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    python = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet",
          "--no-compile", f"{dists['wheel']}[rl]"], cwd=tmp_path)
    work = tmp_path / "work"  # outside the checkout: nothing of the tree on the path
    work.mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "TOURNAMENT_DB", "TOURNAMENT_PLUGINS")}
    env["TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD"] = "1"
    tool = str(venv / "bin" / "tournament")

    where = _run([str(python), "-c", "import tournament; print(tournament.__file__)"],
                 cwd=work, env=env).stdout.strip()
    assert Path(where).is_relative_to(venv), where
    assert "play" in _run([tool, "--help"], cwd=work, env=env).stdout
    played = json.loads(_run([tool, "play", "small", "greedy", "drone", "--json"], cwd=work,
                             env=env).stdout)
    assert played["status"] == "normal"
    (work / "smoke.toml").write_text(SMOKE_CONFIG)
    db = str(work / "smoke.sqlite")
    ran = json.loads(_run([tool, "run", "smoke.toml", "--seeds", "1", "--jobs", "1", "--db", db,
                           "--json"], cwd=work, env=env).stdout)
    assert ran["played"] == 2 and ran["errors"] == ran["faults"] == 0
    _run([tool, "report", "smoke", "--db", db, "--out", str(work / "report")], cwd=work,
         env=env)
    assert (work / "report" / "report.md").is_file()
    assert (work / "report" / "index.html").is_file()
    steps = _run([str(python), "-c", RL_SMOKE], cwd=work, env=env).stdout
    assert int(steps) > 0

    # The guide's one-file route, as written, with nothing but the installed tool.
    (plugin,) = [code for _, title, code in blocks() if title == "hold.py"]
    (commands,) = [code for _, title, code in blocks() if title == f"{FOLDER}hold.py"]
    (work / "hold.py").write_text(plugin)
    env["PATH"] = os.pathsep.join([str(venv / "bin"), env.get("PATH", "")])
    out = _run(["bash", "-euo", "pipefail", "-c", commands], cwd=work, env=env).stdout
    assert "plugin hold.py" in out and "no problems" in out
