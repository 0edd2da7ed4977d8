"""The per-cycle log: written atomically and bounded, read back validated, replayed."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from mobo import Controller, Observation, RobotSpec, simulate  # noqa: E402
from mobo.cli import main  # noqa: E402
from mobo.exceptions import ConfigError, OutputError  # noqa: E402
from mobo.lab.cyclelog import VERSION, CycleLog, read_cycle_log  # noqa: E402
from mobo.lab.replay import log_summary  # noqa: E402

RUN = dict(method="iwgp", solver="grid", seed=0, record=False)


@pytest.fixture(scope="module")
def logged(tmp_path_factory: pytest.TempPathFactory):
    """One short slalom episode with its cycle log, and the same episode without a log."""
    path = tmp_path_factory.mktemp("log") / "slalom.jsonl"
    ep = simulate("slalom", time_limit=6.0, log=CycleLog(path), **RUN)
    plain = simulate("slalom", time_limit=6.0, **RUN)
    return path, ep, plain


def _lines(path: Path) -> list[bytes]:
    return path.read_bytes().split(b"\n")[:-1]


def _write(path: Path, lines: list[bytes]) -> Path:
    path.write_bytes(b"\n".join(lines) + b"\n")
    return path


def test_round_trip_gives_the_episodes_commands(logged):
    """Reading the log back gives the Episode's commands, statuses, weights, scores, poses."""
    path, ep, _ = logged
    d = read_cycle_log(path)
    assert d.problems == () and d.cycles == ep.steps > 0
    assert np.array_equal(d.command, ep.command) and list(d.status) == ep.status
    assert np.array_equal(d.measured, ep.measured)
    assert np.array_equal(d.pose, ep.pose[:-1])
    assert np.array_equal(d.t, ep.t[:-1])
    assert np.array_equal(d.decision_time, ep.decision_time)
    for name in ep.weights:
        assert np.array_equal(d.weights[name], ep.weights[name])
        assert np.array_equal(d.scores[name], ep.scores[name])
    assert d.end["outcome"] == ep.outcome and d.end["t"] == ep.end_time
    assert d.end["pose"] == ep.pose[-1].tolist() and d.end["dropped"] == 0
    assert set(d.safety) <= {"passed", "braked"} and np.isfinite(d.free_distance).all()
    h = d.header
    assert (h["scenario"], h["method"], h["solver"], h["seed"]) == ("slalom", "iwgp", "grid", 0)
    assert h["preset_hash"] == ep.options["preset_hash"] and h["period"] == ep.period
    assert set(h["intervals"]) == set(ep.weights)


def test_logging_changes_no_episode(logged):
    """The same episode with and without a log: identical poses, commands and statuses."""
    _, ep, plain = logged
    assert np.array_equal(ep.pose, plain.pose) and np.array_equal(ep.command, plain.command)
    assert ep.status == plain.status and np.array_equal(ep.clearance, plain.clearance)


def test_guide_waypoints_are_logged(tmp_path: Path):
    """With the map guide every cycle carries the guide's waypoint (the Episode's targets)."""
    path = tmp_path / "guided.jsonl"
    ep = simulate("slalom", time_limit=1.0, guide=True, log=CycleLog(path), **RUN)
    d = read_cycle_log(path)
    assert d.header["guided"] is True
    assert np.array_equal(d.waypoint, ep.targets)


def test_corrupt_and_invalid_utf8_lines_are_skipped_with_their_numbers(logged, tmp_path):
    """A non-JSON line and an invalid UTF-8 line are skipped, named by line number."""
    lines = _lines(logged[0])
    lines[3] = b'{"type": "cycle", "t": 0.1'
    lines[5] = b'{"type": "cycle", "status": "\xff\xfe"}'
    d = read_cycle_log(_write(tmp_path / "bad.jsonl", lines))
    assert [(b.line, b.reason) for b in d.problems] == [(4, "not JSON"), (6, "invalid UTF-8")]
    assert d.cycles == len(lines) - 2 - 2 and d.end is not None
    assert "line 4: not JSON" in d.problem_text()


def test_bad_values_are_named_by_field_and_line(logged, tmp_path):
    """A cycle with a non-numeric command or a NaN-free-but-wrong type says field and line."""
    lines = _lines(logged[0])
    rec = json.loads(lines[2])
    rec["command"] = ["fast", 0.0]
    lines[2] = json.dumps(rec).encode()
    rec = json.loads(lines[4])
    del rec["status"]
    lines[4] = json.dumps(rec).encode()
    d = read_cycle_log(_write(tmp_path / "values.jsonl", lines))
    reasons = {b.line: b.reason for b in d.problems}
    assert set(reasons) == {3, 5}
    assert reasons[3].startswith("command[0]:") and "status" in reasons[5]


def test_bad_header_and_end_fields_are_dropped_and_named(logged, tmp_path):
    """A header or end field of the wrong shape is ignored and named with its line."""
    lines = _lines(logged[0])
    head, end = json.loads(lines[0]), json.loads(lines[-1])
    head["start"], head["intervals"] = ["a", 0, 0], {"heading": "wide"}
    end["contacts"], end["t"] = "many", "late"
    lines[0], lines[-1] = json.dumps(head).encode(), json.dumps(end).encode()
    d = read_cycle_log(_write(tmp_path / "fields.jsonl", lines))
    got = sorted((b.line, b.reason.split(":")[0]) for b in d.problems)
    assert got == [(1, "intervals"), (1, "start[0]"), (len(lines), "contacts"),
                   (len(lines), "t")]
    assert "start" not in d.header and "contacts" not in d.end and d.cycles == len(lines) - 2
    s = log_summary(d)
    assert s["contacts"] is None and s["weights"]["vertex_changes"] is None


def test_a_truncated_log_is_reported(logged, tmp_path):
    """A file cut inside a line: the incomplete line and the missing end line are reported."""
    raw = logged[0].read_bytes()
    cut = raw[:raw.rindex(b"\n", 0, len(raw) // 2) + 40]
    path = tmp_path / "cut.jsonl"
    path.write_bytes(cut)
    d = read_cycle_log(path)
    n_lines = cut.count(b"\n") + 1
    assert [b.line for b in d.problems] == [n_lines, n_lines + 1]
    assert "truncated" in d.problems[0].reason and "no end line" in d.problems[1].reason
    assert d.end is None and log_summary(d)["outcome"] == "unfinished"


def test_unknown_version_and_foreign_files_raise_with_the_line(logged, tmp_path):
    """A newer version, a file that is not a cycle log and an empty file raise ConfigError."""
    lines = _lines(logged[0])
    head = json.loads(lines[0])
    head["version"] = VERSION + 98
    lines[0] = json.dumps(head).encode()
    with pytest.raises(ConfigError, match=r"newer.jsonl:1: version 99 is newer"):
        read_cycle_log(_write(tmp_path / "newer.jsonl", lines))
    with pytest.raises(ConfigError, match=r":1: not a mobo cycle log"):
        read_cycle_log(_write(tmp_path / "other.jsonl", [b'{"method": "iwgp"}']))
    with pytest.raises(ConfigError, match=r":1: not a mobo cycle log \(invalid UTF-8\)"):
        read_cycle_log(_write(tmp_path / "bytes.jsonl", [b"\xff" + lines[0]]))
    (tmp_path / "empty.jsonl").write_bytes(b"")
    with pytest.raises(ConfigError, match="not a mobo cycle log"):
        read_cycle_log(tmp_path / "empty.jsonl")


class _Failing:
    """A controller that answers twice, then raises (a crash in the middle of a run)."""

    behaviours = ()

    def __init__(self) -> None:
        self.calls = 0

    def reset(self) -> None:
        self.calls = 0

    def step(self, obs: Observation):
        from mobo.types import Command

        self.calls += 1
        if self.calls > 2:
            raise RuntimeError("controller crashed")
        return Command(0.05, 0.0)


def test_a_failing_run_leaves_no_partial_log(tmp_path: Path):
    """A run that raises leaves no log and no temporary file; an existing log is unchanged."""
    path = tmp_path / "crash.jsonl"
    with pytest.raises(RuntimeError, match="crashed"):
        simulate("slalom", controller=_Failing(), time_limit=1.0, record=False,
                 log=CycleLog(path))
    assert list(tmp_path.iterdir()) == []
    path.write_text("previous\n")
    with pytest.raises(RuntimeError):
        simulate("slalom", controller=_Failing(), time_limit=1.0, record=False,
                 log=CycleLog(path, overwrite=True))
    assert path.read_text() == "previous\n" and list(tmp_path.iterdir()) == [path]
    with pytest.raises(ConfigError):  # the set-up fails: the log is aborted too
        simulate("slalom", time_limit=-1.0, log=CycleLog(tmp_path / "setup.jsonl"))
    assert list(tmp_path.iterdir()) == [path]


def test_an_existing_log_needs_overwrite(tmp_path: Path):
    """CycleLog refuses an existing file unless overwrite=True (``--force``)."""
    path = tmp_path / "x.jsonl"
    path.write_text("old\n")
    with pytest.raises(OutputError, match="--force"):
        CycleLog(path)


def test_an_unclosed_log_leaves_no_file(tmp_path: Path):
    """A CycleLog dropped without close() (or left by an exception) leaves nothing behind."""
    import gc

    log = CycleLog(tmp_path / "dropped.jsonl", period=0.1)
    log.begin()
    del log
    gc.collect()
    with pytest.raises(KeyError), CycleLog(tmp_path / "raised.jsonl") as log:
        log.begin()
        raise KeyError("in the user's loop")
    assert list(tmp_path.iterdir()) == []


def _user_loop(path: Path, n: int, **kw) -> tuple[list, CycleLog]:
    """A user's own loop: n steps of a Controller, each logged."""
    robot = RobotSpec(radius=0.2, v_max=1.0, omega_max=1.0, accel_max=2.0, alpha_max=4.0,
                      period=0.1)
    ctrl = Controller(robot, "iwgp", "grid", budget=None)
    cmds, v, w = [], 0.0, 0.0
    with CycleLog(path, controller=ctrl, scenario="my-room", **kw) as log:
        for k in range(n):
            obs = Observation(np.array([[1.5, 0.3], [1.6, -0.2]]), (4.0, 0.5), v, w)
            cmd = ctrl.step(obs)
            log.cycle(obs, cmd, t=0.1 * k, pose=(0.1 * k, 0.0, 0.0))
            cmds.append(cmd)
            v, w = cmd.v, cmd.omega
        log.close("success", t=0.1 * n)
    return cmds, log


def test_a_users_own_loop_logs_commands_and_is_capped(tmp_path: Path):
    """CycleLog in a user loop: the header from the controller, commands back, the cap holds."""
    cmds, log = _user_loop(tmp_path / "mine.jsonl", 6, max_cycles=4)
    d = read_cycle_log(tmp_path / "mine.jsonl")
    assert d.header["method"] == "iwgp" and d.header["period"] == 0.1
    assert d.header["scenario"] == "my-room" and "heading" in d.header["intervals"]
    assert d.cycles == 4 and d.end["cycles"] == 6 and d.end["dropped"] == 2
    assert d.command.tolist() == [[c.v, c.omega] for c in cmds[:4]]
    assert d.n_points.tolist() == [2] * 4 and d.end["outcome"] == "success"
    assert log_summary(d)["dropped"] == 2 and log.written == 4


def test_summary_counts_the_weight_jumps_of_the_episode(logged):
    """The replay's jump and vertex counts are mobo.lab.jumps' counts on the Episode."""
    from mobo.control.methods.iwgp import polytope_vertices
    from mobo.lab.jumps import weight_jumps

    path, ep, _ = logged
    d = read_cycle_log(path)
    s = log_summary(d)
    names = list(ep.weights)
    lo, hi = (np.array([d.header["intervals"][n][i] for n in names]) for i in (0, 1))
    j = weight_jumps(ep.weights, names, polytope_vertices(lo, hi))
    assert (s["weights"]["jumps"], s["weights"]["vertex_changes"]) == (j.jumps, j.vertex_changes)
    assert s["weights"]["transitions"] == ep.steps - 1 and j.vertex_changes > 0
    assert s["status_counts"] == {k: ep.status.count(k) for k in set(ep.status)}
    assert s["free_distance_min_m"] == float(d.free_distance.min())
    assert s["path_length_m"] == pytest.approx(
        float(np.hypot(*np.diff(ep.pose[:, :2], axis=0).T).sum()))


def test_mobo_run_log_and_report_end_to_end(tmp_path: Path, capsys):
    """``mobo run --log`` writes a log (``--force`` to replace), ``mobo report`` replays it."""
    log = tmp_path / "run.jsonl"
    argv = ["run", "slalom", "--solver", "grid", "--time-limit", "1", "--log", str(log)]
    assert main(argv) == 0 and read_cycle_log(log).cycles == 20
    assert main(argv) == 2 and "--force" in capsys.readouterr().err
    assert main([*argv, "--force"]) == 0
    capsys.readouterr()
    assert main(["report", str(log)]) == 0
    out = capsys.readouterr().out
    assert "outcome        timeout at 1.00 s (20 cycles" in out and "vertex changes" in out
    assert list(tmp_path.iterdir()) == [log]  # no --out: the summary only
    assert main(["report", str(log), "--out", str(tmp_path / "rep")]) == 0
    names = {p.name for p in (tmp_path / "rep").iterdir()}
    assert names == {"report.md", "path.png", "weights.png", "scores.png", "command.png"}
    assert "without obstacles" not in (tmp_path / "rep" / "report.md").read_text()


def test_mobo_report_on_a_bad_log_is_one_error_line(tmp_path: Path, capsys):
    """A log of a newer version: exit 2 and one ``mobo: error`` line naming file and line."""
    path = tmp_path / "v9.jsonl"
    path.write_text(json.dumps({"type": "header", "format": "mobo-cycle-log",
                                "version": 9}) + "\n")
    assert main(["report", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mobo: error: log: ") and "v9.jsonl:1: version 9" in err
    assert "Traceback" not in err
