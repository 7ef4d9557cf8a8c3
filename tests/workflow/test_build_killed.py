"""A `dataset build` killed with SIGKILL leaves no worker process filming or writing."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def children_of(pid: int) -> set[int]:
    """The live processes whose parent is ``pid`` (from /proc)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                found.add(int(entry.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_killed_build_leaves_no_workers(tmp_path):
    build = subprocess.Popen([sys.executable, "-m", "uavpatrol.cli.main", "dataset", "build", "--worlds", "0-3",
                              "--frames", "300", "--workers", "2", "--out", str(tmp_path / "data"), "--quiet"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 120.0
        while len(workers := children_of(build.pid)) < 2:
            assert build.poll() is None and time.monotonic() < deadline, "the build never started its 2 workers"
            time.sleep(0.2)
        time.sleep(2.0)  # the workers are filming now
        os.kill(build.pid, signal.SIGKILL)
        build.wait(10.0)
        deadline = time.monotonic() + 5.0
        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(alive(w) for w in workers), "workers outlived the killed build"
    finally:
        for pid in [build.pid, *children_of(build.pid), *workers]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
