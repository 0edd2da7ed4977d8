"""The per-cycle log: one JSON line per control cycle, written as it runs, read back validated.

A cycle log (``mobo run --log FILE.jsonl``, ``simulate(..., log=CycleLog(path))`` or a
:class:`CycleLog` in your own loop) is a JSON-lines file of three kinds of line
(docs/logs.md describes every field and its unit):

1. a **header** (``"type": "header"``): ``format`` (:data:`FORMAT`), ``version``
   (:data:`VERSION`), the mobo version, and what the writer knows of the run: scenario,
   plant, method, solver, preset name and hash, seed, period, the behaviours and their
   weight intervals;
2. one **cycle** line per control cycle (``"type": "cycle"``): time, pose, goal, measured
   velocity, command, status, realised weights and behaviour scores, free distance, the
   safety filter's verdict, decision time, number of points, the guide's waypoint;
3. an **end** line (``"type": "end"``): the outcome and how many cycles were run and kept.

Writing is **atomic**: the lines stream into a temporary file next to the target, which is
renamed over it by :meth:`CycleLog.close`; an error or Ctrl-C (:meth:`CycleLog.abort`, or
leaving a ``with`` block by an exception) removes it and leaves no partial file. An existing
file is refused unless ``overwrite=True`` (``--force``). Writing is **bounded**: nothing is
kept in memory per cycle, and at most ``max_cycles`` cycle lines are written (default
:data:`MAX_CYCLES`, about 0.5 kB each); later cycles are counted in the end line's
``dropped``, never written.

Reading (:func:`read_cycle_log`) never shows a traceback for a bad file: a missing or foreign
header and a version newer than :data:`VERSION` raise :class:`~mobo.exceptions.ConfigError`
with the line; a corrupt line (invalid UTF-8, not JSON, a bad value: the message names the
field) is skipped and reported with its line number, and a file without its end line is
reported as truncated.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from mobo.exceptions import ConfigError
from mobo.lab.files import BadLine, atomic_path, check_output
from mobo.types import integer, number

__all__ = ["FORMAT", "MAX_CYCLES", "VERSION", "CycleLog", "CycleLogData", "controller_header",
           "is_cycle_log", "read_cycle_log"]

#: The header's ``format`` value.
FORMAT = "mobo-cycle-log"
#: The format version this mobo writes and the newest it reads.
VERSION = 1
#: Default cap on the cycle lines of one log (at 0.05 s per cycle, 2.8 h of driving).
MAX_CYCLES = 200_000

_ENCODER = json.JSONEncoder(allow_nan=False, separators=(",", ":"))


def _num(x: Any) -> float | None:
    """A float for JSON, ``None`` for NaN and infinities (JSON has neither)."""
    f = x if type(x) is float else float(np.asarray(x, dtype=float).reshape(-1)[0])
    return f if math.isfinite(f) else None


def _vec(x: Any, n: int) -> list[float | None]:
    """The first ``n`` values of ``x`` as JSON numbers."""
    vals = np.asarray(x, dtype=float).reshape(-1)[:n].tolist()
    return [v if math.isfinite(v) else None for v in vals]


def _count_points(points: Any) -> int:
    """Finite (x, y) rows of an observation's points (0 for ``None`` or an empty array)."""
    if points is None:
        return 0
    a = np.asarray(points, dtype=float)
    if a.ndim != 2 or a.shape[0] == 0:
        return 0
    return int(np.isfinite(a).all(axis=1).sum())


def _plain(x: Any) -> Any:
    """``x`` with numpy scalars and arrays, tuples and non-finite floats made JSON-able."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple | np.ndarray):
        return [_plain(v) for v in (x.tolist() if isinstance(x, np.ndarray) else x)]
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return _num(x)
    if x is None or isinstance(x, str):
        return x
    return str(x)


def controller_header(controller: Any) -> dict[str, Any]:
    """Header fields a controller can tell: method, solver, robot limits, behaviours.

    Works for a :class:`~mobo.control.controller.Controller` and for the catalogue's peers
    (a field the object does not have is left out).
    """
    out: dict[str, Any] = {}
    for key, attr in (("method", "method_name"), ("solver", "solver_name")):
        if getattr(controller, attr, None) is not None:
            out[key] = str(getattr(controller, attr))
    robot = getattr(controller, "robot", None)
    for key in ("period", "radius", "v_max", "omega_max"):
        if robot is not None and getattr(robot, key, None) is not None:
            out[key] = float(getattr(robot, key))
    behaviours = list(getattr(controller, "behaviours", ()) or ())
    if behaviours:
        out["behaviours"] = [str(b.name) for b in behaviours]
        out["intervals"] = {str(b.name): [float(b.interval[0]), float(b.interval[1])]
                            for b in behaviours if hasattr(b, "interval")}
    return out


class CycleLog:
    """Writes a cycle log as the run goes (the module docstring: atomic, bounded).

    Use it as a context manager or call :meth:`close` (keep the file) / :meth:`abort`
    (discard it; also when the object is dropped unclosed).
    ``simulate(..., log=CycleLog(path))`` calls :meth:`begin`, :meth:`cycle` every period
    and :meth:`close` itself.

    Args:
        path: the ``.jsonl`` file to write.
        overwrite: replace an existing file (``--force``); otherwise it is refused.
        max_cycles: most cycle lines written; later cycles are only counted.
        controller: fill the header from this controller (:func:`controller_header`).
        **header: further header fields (``scenario``, ``seed``, ``period`` [s], ...).

    Raises:
        OutputError: the file exists (without ``overwrite``) or cannot be written.

    """

    def __init__(self, path: str | os.PathLike[str], *, overwrite: bool = False,
                 max_cycles: int = MAX_CYCLES, controller: Any = None, **header: Any) -> None:
        self.path = check_output(path, None, overwrite=overwrite)
        self.max_cycles = integer("max_cycles", max_cycles, 0)
        self.header = {**(controller_header(controller) if controller is not None else {}),
                       **header}
        self.cycles = 0  # cycles seen (written + dropped)
        self.written = 0
        self._begun = False
        self._stack = contextlib.ExitStack()
        tmp = self._stack.enter_context(atomic_path(self.path))
        self._fh: IO[str] | None = self._stack.enter_context(
            open(tmp, "w", encoding="utf-8", newline="\n"))

    def _line(self, rec: dict[str, Any]) -> None:
        if self._fh is None:
            raise ConfigError("log", f"{self.path}: the log is closed")
        self._fh.write(_ENCODER.encode(rec) + "\n")

    def begin(self, controller: Any = None, **header: Any) -> None:
        """Write the header line: the constructor's fields, then these (later ones win).

        Called by the first :meth:`cycle` or :meth:`close` if not called before.
        """
        if self._begun:
            raise ConfigError("log", f"{self.path}: the header is written already")
        from mobo import __version__

        fields = {**self.header, **(controller_header(controller) if controller else {}),
                  **header}
        self.header = {"type": "header", "format": FORMAT, "version": VERSION,
                       "mobo": __version__, **_plain(fields)}
        self._begun = True
        self._line(self.header)

    def cycle(self, obs: Any, cmd: Any, *, t: float, pose: Any = None, waypoint: Any = None,
              sensed: int | None = None) -> None:
        """Log one control cycle.

        Args:
            obs: the :class:`~mobo.types.Observation` the controller was given.
            cmd: the :class:`~mobo.types.Command` it returned.
            t: time of the decision [s].
            pose: the robot's pose (x [m], y [m], heading [rad]) in the world frame, if known.
            waypoint: the guide's waypoint (x, y) [m] in the world frame, if there is one.
            sensed: readings the sensor returned before any observation stage, if known.

        """
        if not self._begun:
            self.begin()
        k = self.cycles
        self.cycles += 1
        if self.written >= self.max_cycles:
            return
        diag = getattr(cmd, "diagnostics", None) or {}
        rec: dict[str, Any] = {
            "type": "cycle", "k": k, "t": _num(t),
            "pose": None if pose is None else _vec(pose, 3), "goal": _vec(obs.goal, 2),
            "measured": [_num(obs.v), _num(obs.omega)], "command": [_num(cmd.v), _num(cmd.omega)],
            "status": str(cmd.status),
            "weights": {str(n): _num(w) for n, w in cmd.weights.items()},
            "scores": {str(n): _num(s) for n, s in cmd.scores.items()},
            "free_distance": _num(diag["free_distance"]) if "free_distance" in diag else None,
            "safety": None if diag.get("safety") is None else str(diag["safety"]),
            "decision_time": _num(cmd.solve_time),
            "n_points": _count_points(obs.points),
        }
        if "rejected" in diag:
            rec["rejected"] = _vec(diag["rejected"], 2)
        if sensed is not None:
            rec["sensed"] = int(sensed)
        if waypoint is not None:
            rec["waypoint"] = _vec(waypoint, 2)
        self._line(rec)
        self.written += 1

    def close(self, outcome: str | None = None, **end: Any) -> Path:
        """Write the end line and move the file into place; returns its path.

        Args:
            outcome: how the run ended (``success``, ``collision``, ``timeout``, ``stuck``,
                or your own word; ``None``: not said).
            **end: further end fields (``t`` [s], ``pose``, ``goal_distance`` [m],
                ``contacts``, ...).

        """
        if self._fh is None:
            return self.path
        if not self._begun:
            self.begin()
        self._line({"type": "end", "outcome": outcome, "cycles": self.cycles,
                    "written": self.written, "dropped": self.cycles - self.written,
                    **_plain(end)})
        self._fh = None
        self._stack.close()
        return self.path

    def abort(self) -> None:
        """Discard the log: the temporary file is removed, an existing target is unchanged."""
        if self._fh is None:
            return
        self._fh = None
        self._stack.__exit__(RuntimeError, RuntimeError("aborted"), None)

    def __del__(self) -> None:
        """A log dropped without :meth:`close` is discarded (its temporary file removed)."""
        with contextlib.suppress(Exception):
            self.abort()

    def __enter__(self) -> CycleLog:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


# ----------------------------------------------------------------------------- reading
class _Bad(Exception):
    """A line's value that does not validate (the reason names the field)."""


@dataclass(frozen=True)
class CycleLogData:
    """A cycle log read back (:func:`read_cycle_log`): the header, columns, the end line.

    Columns are indexed by kept cycle (``N`` of them), in file order. Missing values are
    NaN (a pose or waypoint that was not logged, a weight not reported).

    Attributes:
        path: the file read.
        header: the header line as a dict.
        k: (N,) cycle indices.
        t: (N,) decision times [s].
        pose: (N, 3) poses (x [m], y [m], heading [rad]), world frame.
        goal: (N, 2) the controller's target (x, y) [m] in the robot frame.
        measured: (N, 2) measured (v [m/s], omega [rad/s]).
        command: (N, 2) commanded (v [m/s], omega [rad/s]).
        status: (N,) command statuses.
        weights: behaviour name -> (N,) realised weights.
        scores: behaviour name -> (N,) behaviour scores of the command.
        free_distance: (N,) free arc length of the command [m] (NaN: not reported).
        safety: (N,) the safety filter's verdict (``passed``, ``braked`` or ``None``).
        decision_time: (N,) wall time of the controller's step [s].
        n_points: (N,) obstacle points in the observation.
        waypoint: (N, 2) the guide's waypoint [m] (world frame; NaN without a guide).
        end: the end line (``None`` when the file has none: truncated).
        problems: lines skipped or missing, with their numbers (from 1).

    """

    path: str
    header: dict[str, Any]
    k: np.ndarray
    t: np.ndarray
    pose: np.ndarray
    goal: np.ndarray
    measured: np.ndarray
    command: np.ndarray
    status: tuple[str, ...]
    weights: dict[str, np.ndarray]
    scores: dict[str, np.ndarray]
    free_distance: np.ndarray
    safety: tuple[str | None, ...]
    decision_time: np.ndarray
    n_points: np.ndarray
    waypoint: np.ndarray
    end: dict[str, Any] | None
    problems: tuple[BadLine, ...]

    @property
    def cycles(self) -> int:
        """Number of cycle lines kept."""
        return int(self.t.shape[0])

    def problem_text(self) -> str | None:
        """One line listing the skipped lines (the first ten), or ``None`` if none."""
        if not self.problems:
            return None
        shown = "; ".join(f"line {b.line}: {b.reason}" for b in self.problems[:10])
        more = f" and {len(self.problems) - 10} more" if len(self.problems) > 10 else ""
        return f"{self.path}: {len(self.problems)} problem(s): {shown}{more}"


def _field_num(rec: dict[str, Any], key: str, optional: bool = False) -> float:
    if key not in rec or (optional and rec[key] is None):
        if optional:
            return math.nan
        raise _Bad(f"{key}: missing")
    try:
        return number(key, rec[key])
    except ConfigError as e:
        raise _Bad(str(e)) from None


def _field_vec(rec: dict[str, Any], key: str, n: int, optional: bool = False) -> list[float]:
    val = rec.get(key)
    if val is None:
        if optional:
            return [math.nan] * n
        raise _Bad(f"{key}: missing")
    if not isinstance(val, list) or len(val) != n:
        raise _Bad(f"{key}: must be a list of {n} numbers, got {val!r:.60}")
    try:
        return [number(f"{key}[{i}]", v) for i, v in enumerate(val)]
    except ConfigError as e:
        raise _Bad(str(e)) from None


def _field_map(rec: dict[str, Any], key: str) -> dict[str, float]:
    val = rec.get(key)
    if not isinstance(val, dict):
        raise _Bad(f"{key}: must be an object of behaviour name -> number, got {val!r:.60}")
    out = {}
    for name, v in val.items():
        if v is None:
            out[name] = math.nan
            continue
        try:
            out[name] = number(f"{key}.{name}", v)
        except ConfigError as e:
            raise _Bad(str(e)) from None
    return out


def _field_str(rec: dict[str, Any], key: str, optional: bool = False) -> str | None:
    val = rec.get(key)
    if val is None and optional:
        return None
    if not isinstance(val, str):
        raise _Bad(f"{key}: must be a string, got {val!r:.60}")
    return val


def _parse_cycle(rec: dict[str, Any]) -> dict[str, Any]:
    """The validated values of one cycle line (raises :class:`_Bad` naming the field)."""
    out: dict[str, Any] = {
        "k": _field_num(rec, "k", optional=True), "t": _field_num(rec, "t"),
        "pose": _field_vec(rec, "pose", 3, optional=True),
        "goal": _field_vec(rec, "goal", 2), "measured": _field_vec(rec, "measured", 2),
        "command": _field_vec(rec, "command", 2), "status": _field_str(rec, "status"),
        "weights": _field_map(rec, "weights"), "scores": _field_map(rec, "scores"),
        "free_distance": _field_num(rec, "free_distance", optional=True),
        "safety": _field_str(rec, "safety", optional=True),
        "decision_time": _field_num(rec, "decision_time"),
        "n_points": _field_num(rec, "n_points"),
        "waypoint": _field_vec(rec, "waypoint", 2, optional=True),
    }
    if out["decision_time"] < 0:
        raise _Bad(f"decision_time: must be >= 0, got {out['decision_time']}")
    if out["n_points"] < 0 or not float(out["n_points"]).is_integer():
        raise _Bad(f"n_points: must be an integer >= 0, got {rec['n_points']!r}")
    return out


def _decode(raw: bytes, last: bool) -> dict[str, Any]:
    """A line's JSON object (raises :class:`_Bad` with the reason); ``last``: no newline."""
    try:
        rec = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise _Bad("invalid UTF-8") from None
    except ValueError:
        raise _Bad("incomplete last line (truncated)" if last else "not JSON") from None
    if not isinstance(rec, dict):
        raise _Bad("not a JSON object")
    return rec


#: Header and end fields with a known shape: name -> (kind, length); others pass as they are.
_SHAPES: dict[str, tuple[str, int]] = {
    "period": ("num", 1), "radius": ("num", 1), "v_max": ("num", 1), "omega_max": ("num", 1),
    "goal_tolerance": ("num", 1), "time_limit": ("num", 1), "t": ("num", 1),
    "goal_distance": ("num", 1), "start": ("vec", 3), "goal_world": ("vec", 2),
    "pose": ("vec", 3), "seed": ("int", 1), "world_seed": ("int", 1), "cycles": ("int", 1),
    "written": ("int", 1), "dropped": ("int", 1), "scenario": ("str", 1),
    "scenario_path": ("str", 1), "plant": ("str", 1), "method": ("str", 1),
    "solver": ("str", 1), "preset": ("str", 1), "preset_hash": ("str", 1),
    "outcome": ("str", 1),
}


def _check_value(rec: dict[str, Any], key: str) -> None:
    """Raise :class:`_Bad` naming ``key`` when its value does not have its known shape."""
    kind, n = _SHAPES[key]
    val = rec[key]
    if val is None:
        return
    if kind == "num":
        _field_num(rec, key)
    elif kind == "vec":
        _field_vec(rec, key, n)
    elif kind == "int" and (isinstance(val, bool) or not isinstance(val, int)):
        raise _Bad(f"{key}: must be an integer, got {val!r:.60}")
    elif kind == "str" and not isinstance(val, str):
        raise _Bad(f"{key}: must be a string, got {val!r:.60}")


def _check_special(rec: dict[str, Any]) -> None:
    """The header's ``intervals`` and the end line's ``contacts`` (raise :class:`_Bad`)."""
    iv = rec.get("intervals")
    if "intervals" in rec and not (isinstance(iv, dict) and all(
            isinstance(v, list) and len(v) == 2 for v in iv.values())):
        raise _Bad(f"intervals: must map behaviour names to [low, high], got {iv!r:.60}")
    if isinstance(iv, dict):
        for name in iv:
            _field_vec(iv, name, 2)
    contacts = rec.get("contacts")
    if "contacts" in rec and not isinstance(contacts, list):
        raise _Bad(f"contacts: must be a list, got {contacts!r:.60}")
    for i, c in enumerate(contacts or ()):
        if not isinstance(c, dict):
            raise _Bad(f"contacts[{i}]: must be an object with t, x, y, step")
        for key in ("t", "x", "y"):
            try:
                _field_num(c, key)
            except _Bad as e:
                raise _Bad(f"contacts[{i}].{e}") from None


def _clean(rec: dict[str, Any], line: int, problems: list[BadLine]) -> dict[str, Any]:
    """``rec`` without the fields that do not validate (each one listed in ``problems``)."""
    out = dict(rec)
    for key in [k for k in rec if k in _SHAPES]:
        try:
            _check_value(rec, key)
        except _Bad as e:
            problems.append(BadLine(line, f"{e} (field ignored)"))
            del out[key]
    for key in ("intervals", "contacts"):
        if key in rec:
            try:
                _check_special({key: rec[key]})
            except _Bad as e:
                problems.append(BadLine(line, f"{e} (field ignored)"))
                del out[key]
    return out


def _check_header(path: Path, rec: dict[str, Any] | None, why: str | None) -> dict[str, Any]:
    """The header of line 1, or ConfigError (not a cycle log, or a newer version)."""
    if rec is None or rec.get("format") != FORMAT or rec.get("type") != "header":
        detail = why or "no header with format " + repr(FORMAT)
        raise ConfigError("log", f"{path}:1: not a mobo cycle log ({detail})")
    version = rec.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise ConfigError("log", f"{path}:1: version: must be an integer >= 1, got "
                          f"{version!r}")
    if version > VERSION:
        raise ConfigError("log", f"{path}:1: version {version} is newer than this mobo "
                          f"reads (up to {VERSION}); upgrade mobo")
    return rec


class _Columns:
    """Cycle values gathered column by column (the reader's only per-cycle state)."""

    KEYS = ("k", "t", "pose", "goal", "measured", "command", "status", "free_distance",
            "safety", "decision_time", "n_points", "waypoint")

    def __init__(self) -> None:
        self.cols: dict[str, list[Any]] = {k: [] for k in self.KEYS}
        self.weights: dict[str, list[float]] = {}
        self.scores: dict[str, list[float]] = {}

    def add(self, c: dict[str, Any]) -> None:
        n = len(self.cols["t"])
        for k in self.KEYS:
            self.cols[k].append(c[k])
        for store, vals in ((self.weights, c["weights"]), (self.scores, c["scores"])):
            for name in vals:
                store.setdefault(name, [math.nan] * n)
            for name, col in store.items():
                col.append(vals.get(name, math.nan))

    def build(self, path: Path, header: dict[str, Any], end: dict[str, Any] | None,
              problems: list[BadLine]) -> CycleLogData:
        c = self.cols

        def arr(key: str, width: int) -> np.ndarray:
            return np.asarray(c[key], dtype=float).reshape(-1, width)

        return CycleLogData(
            str(path), header, np.asarray(c["k"], float), np.asarray(c["t"], float),
            arr("pose", 3), arr("goal", 2), arr("measured", 2), arr("command", 2),
            tuple(c["status"]), {n: np.asarray(v, float) for n, v in self.weights.items()},
            {n: np.asarray(v, float) for n, v in self.scores.items()},
            np.asarray(c["free_distance"], float), tuple(c["safety"]),
            np.asarray(c["decision_time"], float), np.asarray(c["n_points"], int),
            arr("waypoint", 2), end, tuple(problems))


def _header_line(path: Path, fh: IO[bytes]) -> dict[str, Any]:
    """Line 1 of an open log, checked (:func:`_check_header`)."""
    raw = fh.readline()
    first: dict[str, Any] | None = None
    why: str | None = None
    try:
        first = _decode(raw, not raw.endswith(b"\n")) if raw.strip() else None
    except _Bad as e:
        why = str(e)
    return _check_header(path, first, why)


def _body(fh: IO[bytes], cols: _Columns, problems: list[BadLine]) -> tuple[dict[str, Any] | None,
                                                                           int]:
    """Read the lines after the header into ``cols``; the end line and the last line number."""
    end, i = None, 1
    for i, raw in enumerate(fh, 2):
        if not raw.strip():
            continue
        try:
            rec = _decode(raw, not raw.endswith(b"\n"))
            kind = rec.get("type")
            if end is not None:
                raise _Bad(f"a {kind!r:.40} line after the end line")
            if kind == "cycle":
                cols.add(_parse_cycle(rec))
            elif kind == "end":
                end = _clean(rec, i, problems)
            else:
                raise _Bad(f"type: must be 'cycle' or 'end', got {kind!r:.40}")
        except _Bad as e:
            problems.append(BadLine(i, str(e)))
    return end, i


def read_cycle_log(path: str | os.PathLike[str]) -> CycleLogData:
    """Read and validate a cycle log, line by line; bad lines are skipped and listed.

    A header or end field of a known name whose value has the wrong shape is dropped and
    listed too (the line is kept).

    Raises:
        ConfigError: the file cannot be read, its first line is not a cycle-log header, or
            its version is newer than :data:`VERSION` (the message gives the line).

    """
    p = Path(path)
    problems: list[BadLine] = []
    cols = _Columns()
    try:
        with open(p, "rb") as fh:
            header = _clean(_header_line(p, fh), 1, problems)
            end, last = _body(fh, cols, problems)
    except OSError as e:
        raise ConfigError("log", f"cannot read {p}: {e.strerror or e}") from e
    if end is None:
        problems.append(BadLine(last + 1, "truncated: no end line (the run did not finish "
                                          "writing, or the file was cut)"))
    return cols.build(p, header, end, problems)


def is_cycle_log(path: str | os.PathLike[str]) -> bool:
    """Whether the file's first line names the cycle-log format (a quick look, no validation).

    A file that names it but does not validate is still one: :func:`read_cycle_log` then
    says what is wrong with it.
    """
    try:
        with open(path, "rb") as fh:
            first = fh.readline(65536)
    except OSError:
        return False
    return FORMAT.encode() in first
