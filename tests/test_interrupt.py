"""Ctrl-C stops mobo compare and mobo sweep at once: exit 130, one line, files intact."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not hasattr(os, "killpg"), reason="POSIX process groups")

#: Upper bound on every wait [s] (the pool stops in well under a second).
TIMEOUT = 60.0
#: Many short grid episodes: far more than can finish before the signal.
GRID = ["--methods", "iwgp,goal,weighted,hierarchical", "--solver", "grid", "--seeds", "100",
        "--jobs", "2"]


def _default_sigint() -> None:
    """In the child: SIGINT back to its default, as in a terminal's foreground job.

    A test run started as a background job of a shell (``cmd &``) inherits SIGINT ignored,
    and Python then keeps it ignored: the command would never see the Ctrl-C it is tested for.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt(argv: list[str], cwd: Path, started: str) -> tuple[int, str, float]:
    """Run ``mobo argv``, Ctrl-C its process group once ``started`` is on stderr.

    Returns the exit code, stderr and the seconds from the signal to the exit.
    """
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get(
        "PYTHONPATH", "")])}
    p = subprocess.Popen([sys.executable, "-m", "mobo", *argv], cwd=cwd, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         start_new_session=True, preexec_fn=_default_sigint)
    assert p.stderr is not None
    err = bytearray()
    seen = threading.Event()

    def read() -> None:
        assert p.stderr is not None
        while chunk := p.stderr.read1(4096):
            err.extend(chunk)
            if started.encode() in err:
                seen.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert seen.wait(TIMEOUT), f"never started: {err.decode(errors='replace')}"
        time.sleep(1.0)  # let episodes run and finish
        t0 = time.perf_counter()
        os.killpg(p.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
        rc = p.wait(TIMEOUT)
        stop = time.perf_counter() - t0
        reader.join(TIMEOUT)
        time.sleep(0.2)
        with pytest.raises(ProcessLookupError):  # no worker outlives the command
            os.killpg(p.pid, 0)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    return rc, err.decode(errors="replace"), stop


def test_ctrl_c_stops_compare_and_writes_what_finished(tmp_path: Path):
    """SIGINT during compare: exit 130, one 'interrupted' line, --json holds the finished ones."""
    out = tmp_path / "c.json"
    rc, err, stop = _interrupt(["compare", "corridor", *GRID, "--json", str(out)], tmp_path,
                               "episode")
    assert rc == 130 and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("mobo: interrupted: ") and "of 400 episodes finished" in last
    assert stop < 30.0
    if out.exists():  # written atomically: complete JSON, fewer records than asked for
        recs = json.loads(out.read_text())
        assert 0 < len(recs) < 400 and f"{len(recs)} of 400" in last
    assert [p.name for p in tmp_path.iterdir()] in ([], ["c.json"])  # no temporary left


def test_ctrl_c_stops_sweep_with_one_line(tmp_path: Path):
    """SIGINT during sweep: exit 130, one 'interrupted' line, every written line is whole."""
    out = tmp_path / "s.jsonl"
    rc, err, stop = _interrupt(["sweep", "--scenarios", "corridor", "--batch", "1", *GRID,
                                "--out", str(out)], tmp_path, "episode")
    assert rc == 130 and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("mobo: interrupted: ") and "run the same sweep again" in last
    assert stop < 30.0
    lines = out.read_bytes().splitlines()
    assert all(json.loads(x)["key"] for x in lines)
    assert f"{len(lines)} of 400 episodes done" in last
