"""Regenerate ``observations.json``: the recorded regression observations.

Run ``python tests/regression/make_observations.py``. Each case is an
observation in the robot frame (points sampled along obstacle outlines as a
range sensor with 64 beams over 180 deg would see them, up to 1.2 m), with the
measured (v, omega) and a name saying what it exercises.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
BEAMS = 64
FOV = math.pi
RANGE = 1.2


def scan(segments: list[tuple[float, float, float, float]],
         circles: list[tuple[float, float, float]]) -> list[list[float]]:
    """Cast BEAMS rays from the origin against segments (x1, y1, x2, y2) and circles (x, y, r)."""
    pts = []
    for a in np.linspace(-FOV / 2, FOV / 2, BEAMS):
        d = np.array([math.cos(a), math.sin(a)])
        best = RANGE
        for x1, y1, x2, y2 in segments:
            p, e = np.array([x1, y1]), np.array([x2 - x1, y2 - y1])
            m = np.array([[d[0], -e[0]], [d[1], -e[1]]])
            if abs(np.linalg.det(m)) < 1e-12:
                continue
            t, u = np.linalg.solve(m, p)
            if t > 0 and 0 <= u <= 1:
                best = min(best, t)
        for cx, cy, r in circles:
            c = np.array([cx, cy])
            b = d @ c
            disc = b * b - (c @ c - r * r)
            if disc >= 0 and b - math.sqrt(disc) > 0:
                best = min(best, b - math.sqrt(disc))
        if best < RANGE:
            pts.append([round(float(best * d[0]), 6), round(float(best * d[1]), 6)])
    return pts


def cases() -> list[dict]:
    """The recorded cases."""
    out = []

    def add(name, segs, circs, goal, v=0.2, omega=0.0, tags=()):
        out.append({"name": name, "points": scan(segs, circs), "goal": list(goal), "v": v,
                    "omega": omega, "tags": list(tags)})

    for v in (0.0, 0.15, 0.3):
        add(f"free_v{v}", [], [], (3.0, 0.0), v=v, tags=["free"])
    add("free_goal_left", [], [], (1.0, 2.0), tags=["free"])
    add("free_goal_behind", [], [], (-2.0, 0.1), tags=["free", "goal_behind"])
    add("free_goal_behind_right", [], [], (-2.0, -0.5), v=0.1, tags=["free", "goal_behind"])
    for d in (1.0, 0.8, 0.6, 0.45, 0.3):  # the five distances of the wall-ahead test
        add(f"wall_ahead_{d}", [(d, -1.5, d, 1.5)], [], (3.0, 0.0), v=0.2, tags=["wall_ahead"])
    for d in (0.6, 0.4, 0.25):
        add(f"obstacle_ahead_{d}", [], [(d + 0.1, 0.0, 0.1)], (3.0, 0.0), tags=["obstacle_ahead"])
    add("obstacle_ahead_offset", [], [(0.5, 0.08, 0.1)], (3.0, 0.0), tags=["obstacle_ahead"])
    for w in (0.5, 0.35, 0.25):
        add(f"corridor_{w}", [(-0.2, w / 2, 2.0, w / 2), (-0.2, -w / 2, 2.0, -w / 2)], [],
            (3.0, 0.0), tags=["corridor"])
    add("corridor_bend", [(-0.2, 0.2, 0.6, 0.2), (-0.2, -0.2, 1.0, -0.2), (0.6, 0.2, 0.6, 1.0),
                          (1.0, -0.2, 1.0, 1.0)], [], (0.8, 2.0), tags=["corridor"])
    for g in (0.12, 0.15):  # gaps narrower than 2r = 0.16
        add(f"gap_narrow_{g}", [(0.5, -1.5, 0.5, -g / 2), (0.5, g / 2, 0.5, 1.5)], [], (3.0, 0.0),
            v=0.1, tags=["gap_narrow"])
        out[-1]["points"] += [[0.5, -g / 2], [0.5, g / 2]]  # the gap's edges, as a fine scan sees
    add("gap_wide_0.4", [(0.5, -1.5, 0.5, -0.2), (0.5, 0.2, 0.5, 1.5)], [], (3.0, 0.0),
        v=0.1, tags=["gap_wide"])
    for side in (1, -1):
        for d in (0.3, 0.15):
            add(f"wall_side_{'left' if side > 0 else 'right'}_{d}",
                [(-0.5, side * d, 2.0, side * d)], [], (3.0, 0.0), tags=["wall_side"])
    add("wall_side_turning_into", [(-0.5, 0.2, 2.0, 0.2)], [], (3.0, 0.0), v=0.2, omega=0.8,
        tags=["wall_side"])
    add("u_trap", [(0.6, -0.4, 0.6, 0.4), (0.0, 0.4, 0.6, 0.4), (0.0, -0.4, 0.6, -0.4)], [],
        (3.0, 0.0), tags=["trap"])
    rng = np.random.default_rng(7)
    for i in range(6):
        circs = [(float(rng.uniform(0.3, 1.1)), float(rng.uniform(-0.8, 0.8)), 0.075)
                 for _ in range(8)]
        circs = [c for c in circs if math.hypot(c[0], c[1]) > 0.25]
        add(f"clutter_{i}", [], circs, (3.0, float(rng.uniform(-2, 2))),
            v=float(rng.uniform(0, 0.3)), omega=float(rng.uniform(-1, 1)), tags=["clutter"])
    add("goal_here", [], [], (0.01, 0.0), tags=["arrived"])
    add("inside_obstacle", [], [], (3.0, 0.0), tags=["inside"])
    out[-1]["points"] = [[0.03, 0.0], [0.04, 0.02], [0.5, 0.3]]  # a reading inside the disc
    return out


if __name__ == "__main__":
    data = cases()
    (HERE / "observations.json").write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {len(data)} cases")
