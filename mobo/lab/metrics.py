"""Episode metrics and the paper's Table 1 (definitions in docs/metrics.md).

SI inside (metres, seconds, radians); the record keys carry the paper's units in their names
(``min_clearance_cm``, ``avoidance_angle_deg``, ``mean_speed_cms``, ``decision_ms_median``).
Every function here reads an :class:`~mobo.sim.loop.Episode` (or the arrays of one) and never
runs a simulation.

Table 1 has two column sets (:data:`COLUMN_SETS`): ``faithful`` (the default), the paper's
quantities as docs/metrics.md interprets them (A_bz the mean body-obstacle distance while an
obstacle is within sensing range, gamma the mean heading error to the goal bearing while
avoiding, t a response time in seconds, phi per period and per 10 cm of path), and ``legacy``,
the columns of the first tables (A_bz a minimum clearance, gamma a maximum deviation from the
start-goal line, t the decision time). Every legacy record key keeps its meaning.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from mobo.control.catalogue import TABLE_ORDER
from mobo.control.defaults import PAPER_SENSING_RANGE
from mobo.control.methods import PAPER_METHODS
from mobo.exceptions import ConfigError

#: |omega| below this fraction of omega_max counts as "straight" in the oscillation count.
OSCILLATION_FRACTION = 0.10

#: Heading change [rad] after a detection that counts as the response (the t column).
RESPONSE_THRESHOLD = math.radians(5.0)
#: Further thresholds [rad] reported to show the response time's sensitivity (2 and 10 deg).
RESPONSE_SENSITIVITY = (math.radians(2.0), math.radians(10.0))
#: Path length [m] per unit of the per-distance smoothing angle (phi per 10 cm).
SMOOTHING_PATH_UNIT = 0.10
#: Sensing range [m] of an episode whose controller options do not name one: the paper's
#: infrared range (the suite's sensors see 0.8 m, which caps the derived range).
DEFAULT_SENSING_RANGE = PAPER_SENSING_RANGE

#: Keys of an episode record (:func:`episode_record`), in order.
RECORD_KEYS = (
    "scenario", "method", "plant", "seed", "solver", "outcome", "success", "collided",
    "stuck", "time_s", "time_to_goal_s", "min_clearance_cm", "avoidance_angle_deg",
    "mean_speed_cms", "decision_ms_median", "decision_ms_p99", "smoothing_deg",
    "path_length_m", "oscillations", "collisions", "goal_distance_m", "steps", "guide",
    "timeout", "preset", "preset_hash",
    # the faithful columns (docs/metrics.md, "Faithful columns")
    "contact_free", "sensing_range_m", "near_fraction", "near_clearance_cm",
    "avoidance_heading_deg", "detections", "response_s", "response_s_2deg",
    "response_s_10deg", "smoothing_deg_per_10cm",
    "world_seed",  # the generators' seed (held-out worlds pair up by scenario and world seed)
)

#: Table 1 columns as the paper defines them (docs/metrics.md): (header, record key, format).
FAITHFUL_COLUMNS = (
    ("A_bz/cm", "near_clearance_cm", "{:.2f}"),
    ("gamma/deg", "avoidance_heading_deg", "{:.2f}"),
    ("V_bz/(cm/s)", "mean_speed_cms", "{:.2f}"),
    ("t/s", "response_s", "{:.2f}"),
    ("decision/ms", "decision_ms_median", "{:.2f}"),
    ("C_bz/%", "success", "{:.0f}"),
    ("phi/deg", "smoothing_deg", "{:.2f}"),
    ("phi/(deg/10cm)", "smoothing_deg_per_10cm", "{:.2f}"),
)

#: The first tables' columns (``columns="legacy"``): A_bz a minimum clearance, gamma the
#: largest deviation from the start-goal line, t the decision time.
LEGACY_COLUMNS = (
    ("A_bz/cm", "min_clearance_cm", "{:.2f}"),
    ("gamma/deg", "avoidance_angle_deg", "{:.2f}"),
    ("V_bz/(cm/s)", "mean_speed_cms", "{:.2f}"),
    ("t/ms (median)", "decision_ms_median", "{:.2f}"),
    ("t/ms (p99)", "decision_ms_p99", "{:.2f}"),
    ("C_bz/%", "success", "{:.0f}"),
    ("phi/deg", "smoothing_deg", "{:.2f}"),
)

#: Table 1 column sets by name (``table1(..., columns=NAME)``; ``mobo compare --columns``).
COLUMN_SETS = {"faithful": FAITHFUL_COLUMNS, "legacy": LEGACY_COLUMNS}

#: Table 1 columns of the default set.
TABLE1_COLUMNS = FAITHFUL_COLUMNS

#: Extra columns of the extended table.
EXTRA_COLUMNS = (
    ("path/m", "path_length_m", "{:.2f}"),
    ("collided/%", "collided", "{:.0f}"),
    ("stuck/%", "stuck", "{:.0f}"),
    ("timed out/%", "timeout", "{:.0f}"),  # no goal, no contact (stuck included)
    ("oscillations", "oscillations", "{:.1f}"),
)

#: Extra columns of the extended faithful table: the safety columns and the response
#: time's sensitivity to its threshold.
FAITHFUL_EXTRA_COLUMNS = (
    ("min clearance/cm", "min_clearance_cm", "{:.2f}"),
    ("contact-free/%", "contact_free", "{:.0f}"),
    ("t (2 deg)/s", "response_s_2deg", "{:.2f}"),
    ("t (10 deg)/s", "response_s_10deg", "{:.2f}"),
)

#: Order in which methods are listed (others follow alphabetically).
METHOD_ORDER = TABLE_ORDER
#: Paper names of the methods for the table.
METHOD_NAMES = {
    "weighted": "Weighted method",
    "hierarchical": "Hierarchical sequence",
    "iwgp": "Interval weighted goal programming",
    "goal": "Goal programming",
    "dwa": "Dynamic window approach (Fox et al. 1997; peer)",
    "vfh": "VFH+ (Ulrich and Borenstein 1998; peer)",
}

#: The paper's Table 1 (A_bz cm, gamma deg, V_bz cm/s, t s, C_bz %, phi deg).
PAPER_TABLE1 = {
    "weighted": (38.60, 33.40, 21.70, 0.23, 77, 3.1),
    "hierarchical": (36.50, 44.30, 29.30, 0.24, 83, 3.2),
    "iwgp": (41.20, 37.60, 24.00, 0.36, 86, 3.3),
    "goal": (43.50, 47.90, 28.00, 0.25, 82, 3.7),
    "average": (39.95, 40.80, 25.75, 0.27, 82, 3.325),
}


def wrap(a: Any) -> Any:
    """Wrap angles [rad] to (-pi, pi]."""
    return np.arctan2(np.sin(a), np.cos(a))


def path_length(xy: Any) -> float:
    """Length [m] of the polyline through the positions (N, 2) [m]."""
    p = np.asarray(xy, float).reshape(-1, 2)
    if p.shape[0] < 2:
        return 0.0
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


def avoidance_angle(headings: Any, start: Sequence[float], goal: Sequence[float]) -> float:
    """Largest |heading - direction of the start-goal line| [rad], in [0, pi].

    Args:
        headings: headings [rad] over the episode (any branch; wrapped here).
        start: start position (x, y) [m].
        goal: goal position (x, y) [m].

    """
    h = np.asarray(headings, float)
    if h.size == 0:
        return 0.0
    line = math.atan2(goal[1] - start[1], goal[0] - start[0])
    return float(np.max(np.abs(wrap(h - line))))


def smoothing_angle(headings: Any) -> float:
    """Mean |change of heading| per control period [rad] (headings sampled once a period)."""
    h = np.asarray(headings, float)
    if h.size < 2:
        return 0.0
    return float(np.mean(np.abs(wrap(np.diff(h)))))


def oscillations(omega: Any, threshold: float) -> int:
    """Number of sign changes of the turn rate, ignoring samples with |omega| < threshold.

    A left turn, any number of near-straight samples, then a right turn counts once.

    Args:
        omega: commanded turn rates [rad/s] in time order.
        threshold: dead band [rad/s].

    """
    w = np.asarray(omega, float)
    s = np.sign(w[np.abs(w) >= threshold])
    if s.size < 2:
        return 0
    return int(np.count_nonzero(s[1:] != s[:-1]))


def contact_events(ep: Any) -> int:
    """Number of control periods in which at least one new robot-obstacle contact began."""
    return len({c.step for c in ep.contacts})


def min_clearance(ep: Any) -> float:
    """Smallest body-obstacle clearance [m] over the episode; at most 0 if a contact began.

    The clearance is sampled once a control period (``plant.clearance()``); a contact seen
    by the pymunk callback between samples caps the value at 0.
    """
    c = np.asarray(ep.clearance, float)
    m = float(np.min(c)) if c.size else math.inf
    if ep.contacts:
        m = min(m, 0.0)
    return m


def sensing_range(ep: Any) -> float:
    """The sensing range L [m] of the episode's controller (its options, else the default)."""
    ctrl = (ep.options or {}).get("controller") or {}
    value = ctrl.get("sensing_range")
    return DEFAULT_SENSING_RANGE if value is None else float(value)


def near_obstacle(ep: Any) -> np.ndarray:
    """Samples (N + 1,) with an obstacle within sensing range: body clearance < L.

    The phase "while an obstacle is within sensor range" of the faithful A_bz and gamma
    (docs/metrics.md): ``clearance[k]`` is the body-obstacle distance at pose ``k``.
    """
    c = np.asarray(ep.clearance, float)
    return np.isfinite(c) & (c < sensing_range(ep))


def near_clearance(ep: Any) -> float:
    """Mean body-obstacle distance [m] over the samples with an obstacle in range (faithful A_bz).

    Distances in contact (<= 0) count as 0. ``nan`` when no obstacle ever came in range.
    """
    c = np.asarray(ep.clearance, float)[near_obstacle(ep)]
    return float(np.mean(np.maximum(c, 0.0))) if c.size else math.nan


def goal_bearing_error(pose: Any, goal: Sequence[float]) -> np.ndarray:
    """|heading - bearing from the position to the goal| [rad] per pose, in [0, pi].

    Args:
        pose: (M, 3) poses (x [m], y [m], heading [rad]).
        goal: goal position (x, y) [m].

    """
    p = np.asarray(pose, float).reshape(-1, 3)
    bearing = np.arctan2(goal[1] - p[:, 1], goal[0] - p[:, 0])
    return np.abs(wrap(p[:, 2] - bearing))


def avoidance_heading(ep: Any) -> float:
    """Mean |heading - goal bearing| [rad] while an obstacle is in range (faithful gamma).

    ``nan`` when no obstacle ever came in range.
    """
    near = near_obstacle(ep)
    if not near.any():
        return math.nan
    return float(np.mean(goal_bearing_error(ep.pose[near], ep.goal)))


def detections(near: Any) -> np.ndarray:
    """Sample indices where an obstacle came into range after none (or at the start)."""
    n = np.asarray(near, bool)
    if n.size == 0:
        return np.zeros(0, int)
    onset = n.copy()
    onset[1:] &= ~n[:-1]
    return np.flatnonzero(onset)


def response_times(t: Any, headings: Any, near: Any, threshold: float) -> list[float]:
    """Times [s] from each detection to the first heading change of at least ``threshold``.

    A detection (:func:`detections`) is answered by the first later sample whose heading
    differs from the heading at the detection by ``threshold`` or more, searched up to the
    next detection; a detection without such a sample before the next one (or the end)
    gives no time.

    Args:
        t: sample times (M,) [s].
        headings: continuous headings (M,) [rad].
        near: obstacle-in-range flags (M,) (:func:`near_obstacle`).
        threshold: heading change that counts as a response [rad].

    """
    tt, h = np.asarray(t, float), np.asarray(headings, float)
    starts = detections(near)
    ends = [*starts[1:], h.size] if starts.size else []
    out = []
    for k, end in zip(starts, ends, strict=True):
        turned = np.flatnonzero(np.abs(h[k + 1:end] - h[k]) >= threshold)
        if turned.size:
            out.append(float(tt[k + 1 + turned[0]] - tt[k]))
    return out


def response_time(ep: Any, threshold: float = RESPONSE_THRESHOLD) -> float:
    """Mean response time [s] of the episode's detections (faithful t); ``nan`` if none."""
    r = response_times(ep.t, ep.pose[:, 2], near_obstacle(ep), threshold)
    return float(np.mean(r)) if r else math.nan


def smoothing_per_distance(headings: Any, length: float,
                           unit: float = SMOOTHING_PATH_UNIT) -> float:
    """Total |change of heading| [rad] per ``unit`` metres of path; ``nan`` without a path.

    Args:
        headings: headings [rad] sampled once a period.
        length: path length [m] over the same samples.
        unit: path length of one unit [m] (10 cm).

    """
    h = np.asarray(headings, float)
    if h.size < 2 or not length > 0:
        return math.nan
    return float(np.sum(np.abs(wrap(np.diff(h))))) * unit / length


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def faithful_record(ep: Any, length: float) -> dict[str, Any]:
    """The faithful-column keys of an episode record (docs/metrics.md, "Faithful columns").

    Args:
        ep: the episode.
        length: its path length [m] (:func:`path_length`).

    """
    near = near_obstacle(ep)
    h = ep.pose[:, 2]
    deg = math.degrees
    return {
        "contact_free": not ep.contacts,
        "sensing_range_m": sensing_range(ep),
        "near_fraction": float(near.mean()) if near.size else 0.0,
        "near_clearance_cm": _finite(100.0 * near_clearance(ep)),
        "avoidance_heading_deg": _finite(deg(avoidance_heading(ep))),
        "detections": int(detections(near).size),
        "response_s": _finite(response_time(ep)),
        "response_s_2deg": _finite(response_time(ep, RESPONSE_SENSITIVITY[0])),
        "response_s_10deg": _finite(response_time(ep, RESPONSE_SENSITIVITY[1])),
        "smoothing_deg_per_10cm": _finite(deg(smoothing_per_distance(h, length))),
    }


def episode_record(ep: Any) -> dict[str, Any]:
    """The per-episode metric record (keys :data:`RECORD_KEYS`, JSON-able).

    Units are in the key names: cm, deg, cm/s, ms, m, s. Non-finite values are ``None``.
    """
    dt = np.asarray(ep.decision_time, float)
    xy = ep.pose[:, :2]
    length = path_length(xy)
    time = float(ep.end_time)
    rec: dict[str, Any] = {
        "scenario": ep.scenario, "method": ep.method, "plant": ep.plant, "seed": int(ep.seed),
        "solver": ep.solver,
        "guide": (None if not (ep.options or {}).get("guide") else
                  str(ep.options["guide"].get("engage", "always"))),
        "outcome": ep.outcome, "success": ep.outcome == "success",
        "collided": bool(ep.contacts), "stuck": ep.outcome == "stuck",
        "timeout": bool(ep.timed_out),  # the one rule: mobo.sim.termination.timed_out
        "time_s": time, "time_to_goal_s": time if ep.outcome == "success" else None,
        "min_clearance_cm": _finite(100.0 * min_clearance(ep)),
        "avoidance_angle_deg": math.degrees(avoidance_angle(ep.pose[:, 2], ep.start, ep.goal)),
        "mean_speed_cms": 100.0 * length / time if time > 0 else 0.0,
        "decision_ms_median": 1000.0 * float(np.median(dt)) if dt.size else None,
        "decision_ms_p99": 1000.0 * float(np.percentile(dt, 99)) if dt.size else None,
        "smoothing_deg": math.degrees(smoothing_angle(ep.pose[:, 2])),
        "path_length_m": length,
        "oscillations": oscillations(ep.command[:, 1], OSCILLATION_FRACTION * ep.omega_max),
        "collisions": contact_events(ep),
        "goal_distance_m": float(ep.goal_distance),
        "steps": int(ep.steps),
        "preset": (ep.options or {}).get("preset"),
        "preset_hash": (ep.options or {}).get("preset_hash"),
        **faithful_record(ep, length),
        "world_seed": (ep.options or {}).get("world_seed"),
    }
    return rec


def _value(rec: dict[str, Any], key: str) -> float:
    v = rec.get(key)
    if isinstance(v, bool):
        return 100.0 * v
    return math.nan if v is None else float(v)


def _order(methods: Iterable[str]) -> list[str]:
    ms = list(dict.fromkeys(methods))
    known = [m for m in METHOD_ORDER if m in ms]
    return known + sorted(m for m in ms if m not in METHOD_ORDER)


def table_columns(columns: str = "faithful", extended: bool = False
                  ) -> tuple[tuple[str, str, str], ...]:
    """The (header, record key, format) columns of a Table 1.

    Args:
        columns: a name of :data:`COLUMN_SETS` (``faithful`` or ``legacy``).
        extended: add :data:`EXTRA_COLUMNS` (and for ``faithful`` the safety and
            sensitivity columns :data:`FAITHFUL_EXTRA_COLUMNS`).

    Raises:
        ConfigError: an unknown column set.

    """
    if columns not in COLUMN_SETS:
        raise ConfigError("columns", f"unknown column set {columns!r}; known: "
                                     f"{', '.join(COLUMN_SETS)}")
    cols = COLUMN_SETS[columns]
    if not extended:
        return cols
    return cols + (FAITHFUL_EXTRA_COLUMNS if columns == "faithful" else ()) + EXTRA_COLUMNS


def _groups(records: Sequence[dict[str, Any]], by_preset: bool) -> list[tuple[str, Any]]:
    """The (method, preset) row keys in table order (preset ``None`` unless ``by_preset``)."""
    keys = list(dict.fromkeys((r["method"], r.get("preset") if by_preset else None)
                              for r in records))
    order = _order(k[0] for k in keys)
    return sorted(keys, key=lambda k: (order.index(k[0]), str(k[1])))


def table1(records: Sequence[dict[str, Any]], extended: bool = False,
           columns: str = "faithful", by_preset: bool = False) -> list[dict[str, Any]]:
    """Aggregate episode records into Table 1 rows: one per method, then the average row.

    Each column is the mean over the method's episodes of the per-episode value (booleans
    as percentages; episodes where a value is undefined, ``None``, are left out of that
    column); the average row is the mean of the method rows, as in the paper.

    Args:
        records: episode records (:func:`episode_record`).
        extended: also aggregate the extra columns (:func:`table_columns`).
        columns: the column set, ``faithful`` (default) or ``legacy``.
        by_preset: one row per method and preset (e.g. the ``paper`` preset's rows next to
            the tuned ones), ordered by method, then preset name.

    Returns:
        Rows as dicts: ``method``, ``episodes`` (and ``preset`` with ``by_preset``) and one
        entry per column header.

    """
    cols = table_columns(columns, extended)
    rows = []
    for m, pre in _groups(records, by_preset):
        rs = [r for r in records
              if r["method"] == m and (not by_preset or r.get("preset") == pre)]
        row: dict[str, Any] = {"method": m, "episodes": len(rs)}
        if by_preset:
            row["preset"] = pre
        for head, key, _ in cols:
            vals = np.array([_value(r, key) for r in rs], float)
            vals = vals[np.isfinite(vals)]
            row[head] = float(vals.mean()) if vals.size else math.nan
        rows.append(row)
    if rows:
        avg: dict[str, Any] = {"method": "average", "episodes": sum(r["episodes"] for r in rows)}
        for head, _, _ in cols:
            vals = np.array([r[head] for r in rows], float)
            vals = vals[np.isfinite(vals)]
            avg[head] = float(vals.mean()) if vals.size else math.nan
        rows.append(avg)
    return rows


def table1_markdown(records: Sequence[dict[str, Any]], extended: bool = False,
                    paper_names: bool = True, columns: str = "faithful",
                    by_preset: bool = False) -> str:
    """Table 1 as a markdown table (a row per method plus the average row).

    Args:
        records: episode records.
        extended: add the extra columns (:func:`table_columns`).
        paper_names: write the paper's method names ("Interval weighted goal programming").
        columns: the column set, ``faithful`` (default) or ``legacy``.
        by_preset: a row per method and preset, labelled ``name [preset]``.

    """
    cols = table_columns(columns, extended)
    rows = table1(records, extended, columns, by_preset)
    head = ["Decision method", "n"] + [c[0] for c in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] + ["---:"] * (len(head) - 1))
             + "|"]
    for row in rows:
        name = row["method"]
        label = ("Average value" if name == "average" else METHOD_NAMES.get(name, name)) \
            if paper_names else name
        if row.get("preset") is not None:
            label += f" [{row['preset']}]"
        cells = [label, str(row["episodes"])]
        for h, _, fmt in cols:
            v = row[h]
            cells.append(fmt.format(v) if math.isfinite(v) else "-")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def paper_table1_markdown() -> str:
    """The paper's Table 1 as a markdown table (t in s, as printed)."""
    head = ["Decision method", "A_bz/cm", "gamma/deg", "V_bz/(cm/s)", "t/s", "C_bz/%", "phi/deg"]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for m in (*PAPER_METHODS, "average"):
        a, g, v, t, c, p = PAPER_TABLE1[m]
        label = "Average value" if m == "average" else METHOD_NAMES[m]
        lines.append(f"| {label} | {a:.2f} | {g:.2f} | {v:.2f} | {t:.2f} | {c:.0f} | {p:.3g} |")
    return "\n".join(lines)


def outcome_matrix_markdown(records: Sequence[dict[str, Any]]) -> str:
    """Scenario x method table of outcomes (success counts over seeds, other outcomes abbreviated).

    Each cell is ``successes/episodes`` followed by the other outcomes' initials
    (``c`` collision, ``s`` stuck, ``t`` timeout) with counts when above one.
    """
    methods = _order(r["method"] for r in records)
    scenarios = list(dict.fromkeys(r["scenario"] for r in records))
    lines = ["| scenario | " + " | ".join(methods) + " |",
             "|---|" + "---|" * len(methods)]
    for s in scenarios:
        cells = []
        for m in methods:
            rs = [r for r in records if r["scenario"] == s and r["method"] == m]
            ok = sum(r["success"] for r in rs)
            other = []
            for out, ch in (("collision", "c"), ("stuck", "s"), ("timeout", "t")):
                n = sum(r["outcome"] == out for r in rs)
                if n:
                    other.append(ch if n == 1 else f"{n}{ch}")
            cells.append(f"{ok}/{len(rs)}" + (f" ({' '.join(other)})" if other else ""))
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
