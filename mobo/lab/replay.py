"""``mobo report FILE.jsonl``: the replay of a cycle log (:mod:`mobo.lab.cyclelog`).

:func:`log_summary` condenses a log: outcome, time, path length, contacts (when the end
line has them), status counts, mean and smallest free distance, the safety filter's
brakes, decision times and how the realised weights move between cycles
(:func:`mobo.lab.jumps.weight_jumps`: jumps by more than 0.1 and changes of the nearest vertex
of the weight polytope built from the header's intervals). :func:`replay_report` writes
``report.md`` and four figures into a folder (:mod:`mobo.lab.plots`): ``path.png`` (over
the world when the scenario loads), ``weights.png``, ``scores.png`` and ``command.png``.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from mobo.control.methods.iwgp import polytope_vertices
from mobo.lab.cyclelog import CycleLogData
from mobo.lab.jumps import JUMP_THRESHOLD, weight_jumps

__all__ = ["log_summary", "log_world", "replay_report", "summary_text", "weight_moves"]


def _path_length(data: CycleLogData) -> float:
    """Length [m] of the logged path: the cycles' poses, then the end line's pose."""
    xy = data.pose[:, :2]
    end_pose = (data.end or {}).get("pose")
    if isinstance(end_pose, list) and len(end_pose) >= 2 and None not in end_pose[:2]:
        xy = np.vstack([xy, np.asarray(end_pose[:2], float)])
    xy = xy[np.isfinite(xy).all(axis=1)]
    return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


def _end_time(data: CycleLogData) -> float | None:
    t = (data.end or {}).get("t")
    if isinstance(t, int | float) and not isinstance(t, bool) and math.isfinite(t):
        return float(t)
    period = data.header.get("period")
    if data.cycles and isinstance(period, int | float):
        return float(data.t[-1]) + float(period)
    return float(data.t[-1]) if data.cycles else None


def _stat(x: np.ndarray, fn: Any) -> float | None:
    x = x[np.isfinite(x)]
    return float(fn(x)) if x.size else None


def _vertices(names: list[str], intervals: Any) -> np.ndarray | None:
    """The vertices of W from the header's intervals (``None`` when they do not all parse)."""
    if not names or not isinstance(intervals, dict) or not set(names) <= set(intervals):
        return None
    try:
        lo, hi = (np.array([float(intervals[n][i]) for n in names]) for i in (0, 1))
    except (TypeError, ValueError, IndexError, KeyError):
        return None
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (lo <= hi).all()):
        return None
    return polytope_vertices(lo, hi)


def weight_moves(data: CycleLogData) -> dict[str, Any]:
    """How the realised weights move between consecutive cycles of a log.

    Returns:
        ``transitions`` (consecutive cycle pairs with finite weights), ``jumps`` (pairs
        whose weights change by more than ``threshold`` in the largest component) and
        ``jump_rate``, ``vertex_changes`` and ``vertex_rate`` (pairs whose nearest vertex
        of W changes; ``None`` when the header has no intervals), ``mean_change``.

    """
    names = list(data.weights)
    vertices = _vertices(names, data.header.get("intervals"))
    j = weight_jumps(data.weights, names, vertices)
    has_v = vertices is not None
    return {"transitions": j.pairs, "jumps": j.jumps, "jump_rate": j.jump_rate,
            "vertex_changes": j.vertex_changes if has_v else None,
            "vertex_rate": j.vertex_rate if has_v else None, "mean_change": j.mean_change,
            "threshold": JUMP_THRESHOLD}


def log_summary(data: CycleLogData) -> dict[str, Any]:
    """The replay's numbers (SI units; ``None`` where the log has no value).

    Returns:
        A dict: the header's ``scenario``, ``method``, ``plant``, ``solver``, ``seed``,
        ``preset``; ``outcome`` (``"unfinished"`` without an end line), ``time_s``,
        ``cycles`` (kept) and ``dropped`` (over the writer's cap), ``path_length_m``,
        ``contacts`` (``None`` when not logged), ``status_counts``, ``free_distance_mean_m``
        and ``free_distance_min_m``, ``braked`` (cycles the safety filter replaced the
        command), ``decision_ms_median`` and ``decision_ms_max``, ``weights``
        (:func:`weight_moves`) and
        ``problems`` (skipped or missing lines).

    """
    h, end = data.header, data.end or {}
    contacts = end.get("contacts")
    return {
        **{k: h.get(k) for k in ("scenario", "method", "plant", "solver", "seed", "preset")},
        "outcome": end.get("outcome") if data.end is not None else "unfinished",
        "time_s": _end_time(data), "cycles": data.cycles,
        "dropped": int(end.get("dropped") or 0), "path_length_m": _path_length(data),
        "contacts": len(contacts) if isinstance(contacts, list) else None,
        "status_counts": dict(Counter(data.status).most_common()),
        "free_distance_mean_m": _stat(data.free_distance, np.mean),
        "free_distance_min_m": _stat(data.free_distance, np.min),
        "braked": sum(s == "braked" for s in data.safety),
        "decision_ms_median": _stat(1e3 * data.decision_time, np.median),
        "decision_ms_max": _stat(1e3 * data.decision_time, np.max),
        "weights": weight_moves(data),
        "problems": len(data.problems),
    }


def summary_text(s: dict[str, Any]) -> str:
    """The summary as aligned text lines (what ``mobo report FILE.jsonl`` prints)."""
    def f(v: Any, fmt: str) -> str:
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else fmt.format(v)

    w = s["weights"]
    statuses = ", ".join(f"{k} {v}" for k, v in s["status_counts"].items()) or "-"
    known = ", ".join(f"{k} {s[k]}" for k in ("method", "plant", "solver", "seed", "preset")
                      if s[k] is not None)
    return "\n".join([
        f"{s['scenario'] or 'cycle log'}: {known or 'no run details in the header'}",
        f"  outcome        {s['outcome']} at {f(s['time_s'], '{:.2f}')} s ({s['cycles']} "
        f"cycles logged, {s['dropped']} over the cap)",
        f"  path           {s['path_length_m']:.2f} m, contacts {f(s['contacts'], '{}')}",
        f"  status         {statuses}",
        f"  free distance  mean {f(s['free_distance_mean_m'], '{:.3f}')} m, smallest "
        f"{f(s['free_distance_min_m'], '{:.3f}')} m; safety filter braked {s['braked']} "
        "cycles",
        f"  decision time  {f(s['decision_ms_median'], '{:.2f}')} ms median, "
        f"{f(s['decision_ms_max'], '{:.2f}')} ms max",
        f"  weights        {w['transitions']} transitions: jumps > {w['threshold']:g} "
        f"{w['jumps']} ({f(w['jump_rate'], '{:.1%}')}), vertex changes "
        f"{f(w['vertex_changes'], '{}')} ({f(w['vertex_rate'], '{:.1%}')}), mean change "
        f"{f(w['mean_change'], '{:.3f}')}",
        f"  problems       {s['problems']} line(s) skipped or missing",
    ])


def log_world(header: dict[str, Any]) -> tuple[list[tuple[str, Any, float, bool]], str | None]:
    """The obstacles at t = 0 of the log's world, and why not when they cannot be drawn.

    The scenario is loaded from the header's ``scenario_path`` when that file exists, else by
    its ``scenario`` name, and built with the header's ``world_seed``.
    """
    from mobo.sim.episode import _outline_tuple
    from mobo.sim.scenario import build_world, load_scenario

    path, name = header.get("scenario_path"), header.get("scenario")
    source = path if isinstance(path, str) and Path(path).is_file() else name
    if not isinstance(source, str):
        return [], "the log names no scenario"
    try:
        scn = load_scenario(source)
        seed = header.get("world_seed")
        world = build_world(scn, seed=seed if isinstance(seed, int) else None)
        return [_outline_tuple(o) for o in world.obstacles_outline(0.0)], None
    except Exception as e:  # noqa: BLE001 - a path without obstacles is still a figure
        return [], f"scenario {source!r} not loaded: {e}"


def replay_report(data: CycleLogData, out: str | Path) -> Path:
    """Write ``report.md`` (the summary) and the four figures into ``out``; returns the md."""
    from mobo.lab.plots import plot_log_command, plot_log_path, plot_log_series

    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    s = log_summary(data)
    obstacles, note = log_world(data.header)
    figs = [plot_log_path(data, str(outdir / "path.png"), obstacles),
            plot_log_series(data.t, data.weights, str(outdir / "weights.png"), "weight"),
            plot_log_series(data.t, data.scores, str(outdir / "scores.png"), "score"),
            plot_log_command(data, str(outdir / "command.png"))]
    lines = [f"# Cycle log {Path(data.path).name}", "", "```", summary_text(s), "```", ""]
    if note:
        lines += [f"The path is drawn without obstacles: {note}.", ""]
    if data.problems:
        lines += ["## Problems", ""] + [f"- line {b.line}: {b.reason}"
                                        for b in data.problems] + [""]
    lines += ["## Figures", ""] + [f"![{Path(f).stem}]({Path(f).name})" for f in figs]
    md = outdir / "report.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return md
