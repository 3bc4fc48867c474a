"""The README's commands and its strategy example really run."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_starts_with_the_two_setup_commands():
    text = README.read_text()
    first_block = re.search(r"```sh\n(.*?)```", text, re.S).group(1)
    assert "pip install -e . && tournament run" in first_block
    tests = [line.split("#")[0].strip() for line in first_block.splitlines()
             if "pytest" in line]
    assert tests == ["pip install -e '.[test]' && pytest -n auto"]
    ci = (README.parent / ".ci" / "run").read_text()
    assert ci.strip().splitlines()[-1] == tests[0]  # CI runs exactly the README's command


def test_readme_strategy_example_runs():
    text = README.read_text()
    section = text.split("## Writing a strategy", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    env = dict(os.environ, TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD="1")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env=env, check=False, timeout=120)
    assert result.returncode == 0, result.stderr
    status, intercepted, _, infiltrated, _ = result.stdout.split()
    assert status == "normal" and int(intercepted) + int(infiltrated) <= 3
