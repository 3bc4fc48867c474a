"""The strategy guide works as written: its files are written out and its commands run."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GUIDE = ROOT / "docs" / "writing-a-strategy.md"
FOLDER = "in the folder of "
"""The title of a shell block that the guide runs in the folder of one of its files."""


def blocks() -> list[tuple[str, str | None, str]]:
    """(language, title, code) of every fenced code block of the guide."""
    pattern = r'^```(\w+)(?: title="([^"]+)")?\n(.*?)^```'
    return re.findall(pattern, GUIDE.read_text(), re.S | re.M)


def run(script: str, cwd: Path, env: dict[str, str]) -> str:
    result = subprocess.run(["bash", "-euo", "pipefail", "-c", script], cwd=cwd, env=env,
                            capture_output=True, text=True, check=False, timeout=300)
    assert result.returncode == 0, f"{script}\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result.stdout


@pytest.fixture
def guide_env(tmp_path) -> dict[str, str]:
    """The guide's files written out, and an environment whose tools are this Python's."""
    for _, title, code in blocks():
        if title and not title.startswith(FOLDER):
            path = tmp_path / title
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(code)
    env = {k: v for k, v in os.environ.items()
           if k not in ("TOURNAMENT_PLUGINS", "PYTHONPATH", "TOURNAMENT_DB")}
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    return env


def test_the_one_file_route_runs_as_written(tmp_path, guide_env):
    shells = [(title, code) for lang, title, code in blocks() if title.startswith(FOLDER)]
    assert [t for t, _ in shells] == [f"{FOLDER}hold.py", f"{FOLDER}goalkeeper.py",
                                      f"{FOLDER}test_goalkeeper.py"]
    outputs = [run(code, tmp_path, guide_env) for _, code in shells]
    assert "hold" in outputs[0] and "no problems" in outputs[0]
    assert "plugin goalkeeper.py" in outputs[1] and "12 matches: normal 12" in outputs[1]
    assert "2 passed" in outputs[2]


def test_the_packaged_route_runs_as_written(tmp_path, guide_env):
    (install,) = [code for lang, title, code in blocks()
                  if lang == "sh" and "pip install ./my-plugin" in code]
    # Installed into a folder of its own here, not into the test environment.
    install = install.replace("pip install ./my-plugin",
                              f"{sys.executable} -m pip install --quiet --no-deps "
                              "--no-build-isolation --target site ./my-plugin")
    guide_env.pop("TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD", None)
    guide_env["PYTHONPATH"] = str(tmp_path / "site")
    out = run(install, tmp_path, guide_env)
    assert ("still (defender; plugin my-plugin, my-roboflag-plugin 0.1.0): Defenders stay "
            "where they start") in out  # the distribution it came from, as the guide says
    assert "4 matches: normal 4" in out
