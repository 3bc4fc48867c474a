"""The README's commands and its strategy example really run, and what it names is so."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from tournament.runs import config

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_starts_with_the_two_setup_commands():
    text = README.read_text()
    first_block = re.search(r"```sh\n(.*?)```", text, re.S).group(1)
    assert "pip install -e . && tournament run" in first_block
    tests = [line.split("#")[0].strip() for line in first_block.splitlines()
             if "pytest" in line]
    assert tests == ["pip install -e '.[test]' && pytest -n auto --dist worksteal"]
    ci = (README.parent / ".ci" / "run").read_text()
    assert ci.strip().splitlines()[-1] == tests[0]  # CI runs exactly the README's command


def test_readme_is_short():
    assert len(README.read_text().splitlines()) <= 200


def test_readme_names_the_default_tournament():
    section = README.read_text().split("## The default tournament", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `([\w-]+)` \|", section, re.M)
    assert set(rows) == {*config.DEFAULT_DEFENDERS, *config.DEFAULT_ATTACKERS,
                         *config.DEFAULT_ARENAS}
    assert f"{config.DEFAULT_SEEDS} seeds each" in section
    matches = (len(config.DEFAULT_DEFENDERS) * len(config.DEFAULT_ATTACKERS)
               * len(config.DEFAULT_ARENAS) * config.DEFAULT_SEEDS)
    assert f"({matches} matches)" in section


def test_readme_links_lead_to_files():
    links = re.findall(r"\]\(([^)#]+)\)", README.read_text())
    assert links
    missing = [link for link in links if not (README.parent / link).exists()]
    assert not missing


def test_readme_strategy_example_runs_and_is_a_plugin(tmp_path):
    text = README.read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    (tmp_path / "goalkeeper.py").write_text(code)
    env = dict(os.environ, TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD="1")
    result = subprocess.run([sys.executable, "goalkeeper.py"], capture_output=True, text=True,
                            env=env, check=False, timeout=120, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    status, intercepted, _, infiltrated, _ = result.stdout.split()
    assert status == "normal" and int(intercepted) + int(infiltrated) <= 3
    assert "export TOURNAMENT_PLUGINS=goalkeeper.py\ntournament check goalkeeper" in text
    env["TOURNAMENT_PLUGINS"] = "goalkeeper.py"
    checked = subprocess.run([sys.executable, "-m", "tournament.cli", "check", "goalkeeper",
                              "--arenas", "small", "thesis-300"], capture_output=True,
                             text=True, env=env, check=False, timeout=120, cwd=tmp_path)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "no problems" in checked.stdout
