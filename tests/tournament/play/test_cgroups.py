"""Control groups for the sandbox's children."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tournament.play import cgroups

needs_groups = pytest.mark.skipif(not cgroups.available(), reason="needs control groups (root)")


@needs_groups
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
    cgroups.remove(str(tmp_path / "gone"))  # removed already, by another process's sweep
    stale = tmp_path / "roboflag-999999999-x"
    (stale / "child-1").mkdir(parents=True)
    real_rmdir = os.rmdir

    def racing(path, *args, **kwargs):
        real_rmdir(path)
        raise FileNotFoundError(path)  # as if another process got there first

    monkeypatch.setattr(cgroups.os, "rmdir", racing)
    cgroups.remove(str(stale))
    assert not stale.exists()


@pytest.mark.skipif(not cgroups.cpu_available(), reason="needs the cpu controller (root)")
def test_a_child_group_gets_a_share_of_the_cpus_lifted_as_it_is_killed():
    groups = cgroups.make("test-cpu")
    assert groups is not None and "cpu" in groups
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        paths = cgroups.enter(groups, "child", sleeper.pid, cpus=0.5)
        cpu = Path(groups["cpu"]) / "child"
        v1 = (cpu / "cpu.cfs_quota_us").exists()
        quota = (cpu / ("cpu.cfs_quota_us" if v1 else "cpu.max")).read_text().split()
        assert quota[0] == str(cgroups.PERIOD_US // 2)
        cgroups.unthrottle(paths)
        quota = (cpu / ("cpu.cfs_quota_us" if v1 else "cpu.max")).read_text().split()
        assert quota[0] in ("-1", "max")
    finally:
        sleeper.kill()
        sleeper.wait()
    for path in dict.fromkeys(groups.values()):
        cgroups.remove(path)


def _hierarchy(monkeypatch, root: Path, own: dict[str, str]) -> None:
    monkeypatch.setattr(cgroups, "ROOT", root)
    monkeypatch.setattr(cgroups, "_own_paths", lambda: own)
    monkeypatch.setattr(cgroups.os, "geteuid", lambda: 0)


def test_v1_groups_lie_below_the_tools_own_group_where_it_has_one(tmp_path, monkeypatch):
    for kind in ("memory", "pids", "cpu"):
        (tmp_path / kind).mkdir()
    (tmp_path / "memory" / "session" / "me").mkdir(parents=True)
    _hierarchy(monkeypatch, tmp_path, {"memory": "/session/me", "pids": "/", "cpu": "/"})
    assert cgroups.own_group("memory") == tmp_path / "memory" / "session" / "me"
    groups = cgroups.make("t")
    assert groups is not None and set(groups) == {"memory", "pids", "cpu"}
    assert Path(groups["memory"]).parent == tmp_path / "memory" / "session" / "me"
    assert Path(groups["pids"]).parent == tmp_path / "pids"
    assert Path(groups["cpu"]).parent == tmp_path / "cpu"


@pytest.mark.parametrize(("handed_down", "where", "cpu"), [
    ("memory pids", "own", False),          # the tool's group hands down memory and pids
    ("", "root", True),                     # it hands down nothing: the root's groups
])
def test_v2_groups_go_where_the_controllers_are_handed_down(tmp_path, monkeypatch, handed_down,
                                                            where, cpu):
    (tmp_path / "cgroup.controllers").write_text("cpu memory pids\n")
    (tmp_path / "cgroup.subtree_control").write_text("cpu memory pids\n")
    own = tmp_path / "user.slice" / "me"
    own.mkdir(parents=True)
    (own / "cgroup.subtree_control").write_text(handed_down + "\n")
    _hierarchy(monkeypatch, tmp_path, {"": "/user.slice/me"})
    assert cgroups.available() and cgroups.cpu_available() is cpu
    groups = cgroups.make("t")
    assert groups is not None and len(set(groups.values())) == 1
    made = Path(groups["memory"])
    assert made.parent == (own if where == "own" else tmp_path)
    assert set((made / "cgroup.subtree_control").read_text().split()) == {
        "+memory", "+pids", *(["+cpu"] if cpu else [])}


@pytest.mark.skipif(not cgroups.freezer_available(), reason="needs the cgroup freezer (root)")
def test_a_child_left_frozen_by_a_process_that_died_is_thawed_and_dies_at_the_next_sweep():
    # A worker killed while its seat's child was frozen between calls: the child's SIGKILL
    # waits for a thaw (cgroup v1), and nothing but the groups' sweep is left to give it.
    # The owner lives until the child is seen frozen: another process's sweep (a tournament
    # beside this test) would otherwise thaw the child first.
    worker = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    owner = worker.pid
    made = []
    for kind in [*cgroups.REQUIRED, "freezer"]:
        group = cgroups._base(kind) / f"{cgroups.PREFIX}{owner}-test"
        group.mkdir(exist_ok=True)
        made.append(str(group))
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        paths = cgroups.enter({str(i): p for i, p in enumerate(made)}, "child-1", sleeper.pid)
        cgroups.freeze(cgroups.freezer_files(paths), True)
        sleeper.kill()
        with pytest.raises(subprocess.TimeoutExpired):
            sleeper.wait(timeout=0.3)  # frozen, it cannot die
        worker.kill()
        worker.wait()  # the owner gone: its groups are the sweep's
        cgroups.sweep()
        assert sleeper.wait(timeout=5) == -9
    finally:
        for path in made:
            cgroups.freeze(cgroups.freezer_files([path, os.path.join(path, "child-1")]), False)
        worker.kill()
        worker.wait()
        sleeper.kill()
        sleeper.wait()
        for path in made:
            cgroups.remove(path)
    assert not any(Path(p).exists() for p in made)
