"""Control groups for the sandbox's children."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tournament.play import cgroups

pytestmark = pytest.mark.skipif(not cgroups.available(), reason="needs control groups (root)")


def test_a_child_group_holds_a_process_and_its_limits_and_goes_away():
    groups = cgroups.make("test")
    assert groups is not None
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        paths = cgroups.enter(groups, "child", sleeper.pid)
        assert paths and all(str(sleeper.pid) in (Path(p) / "cgroup.procs").read_text().split()
                             for p in paths)
        cgroups.limit(paths, 64 << 20, 5)
        memory = next(p for p in paths if (Path(p) / "memory.limit_in_bytes").exists()
                      or (Path(p) / "memory.max").exists())
        limit_file = "memory.limit_in_bytes" if (Path(memory) / "memory.limit_in_bytes"
                                                 ).exists() else "memory.max"
        assert int((Path(memory) / limit_file).read_text()) == 64 << 20
    finally:
        sleeper.kill()
        sleeper.wait()
    for path in dict.fromkeys(groups.values()):
        cgroups.remove(path)
        assert not Path(path).exists()


def test_groups_that_vanish_under_a_sweep_are_no_fault(tmp_path, monkeypatch):
    from pathlib import Path

    from tournament.play import cgroups

    stale = tmp_path / "roboflag-999999999-x"
    (stale / "child-1").mkdir(parents=True)
    real_rglob = Path.rglob

    def vanishing(self, pattern):
        for path in real_rglob(self, pattern):
            (stale / "child-1").rmdir()  # another process's sweep gets there first
            yield path
            raise FileNotFoundError(str(path))

    monkeypatch.setattr(Path, "rglob", vanishing)
    cgroups.remove(str(stale))  # no exception: what is gone is gone
    assert not stale.exists()
