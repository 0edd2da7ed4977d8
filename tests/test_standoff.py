"""The standoff rule (mobo.control.standoff, docs/formulation.md 3.6): never close on a near point.

The remaining static contacts of issue 12 were a robot creeping into a wall whose readings the
inside projection put on its ring, beyond the safety margin, every period. Each test builds
that situation; the old rule (standoff = the safety margin) is checked to touch where cheap.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from mobo.control.controller import Controller
from mobo.control.geometry import arc_pose
from mobo.control.inside import project_inside
from mobo.control.safety import SafetyFilter, stopping_distance
from mobo.control.standoff import derived_standoff, zone_extent
from mobo.exceptions import ConfigError
from mobo.types import Observation, RobotSpec, to_frame

SPEC = RobotSpec(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                 period=0.05)
#: The suite presets' projection margin, beyond the 1 cm safety margin.
RING = 0.015


ANGLES = np.radians(np.linspace(-60.0, 60.0, 15))


def _advance(pose: np.ndarray, v: float, omega: float, t: float) -> np.ndarray:
    """World pose after ``t`` [s] of (v, omega) from ``pose`` (exact arc)."""
    x, y, th = (float(q) for q in arc_pose(v, omega, t))
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * x - s * y, pose[1] + s * x + c * y, pose[2] + th])


def _fan(pose: np.ndarray, wall_x: float) -> np.ndarray:
    """Robot-frame returns of the suite's 15-ray 120 deg 0.8 m fan off the wall x = wall_x."""
    c = np.cos(pose[2] + ANGLES)
    r = np.where(c > 1e-9, (wall_x - pose[0]) / np.where(c > 1e-9, c, 1.0), np.inf)
    ok = r <= 0.8
    return np.column_stack((r[ok] * np.cos(ANGLES[ok]), r[ok] * np.sin(ANGLES[ok])))


def _drive_at_wall(standoff: float | str, gap: float, method: str, heading: float,
                   periods: int = 200) -> float:
    """Least true clearance [m] of a robot sent past a wall ``gap`` [m] ahead of its disc.

    The wall is the line x = radius + gap, the goal (1.2, 0.5) beyond it; the robot starts at
    the origin with ``heading`` [rad]. Every period the controller sees the fan's exact
    returns; the ones inside ``radius + RING`` are projected onto that ring.
    """
    ctrl = Controller(SPEC, method, "grid", budget=None, inside_margin=RING, standoff=standoff)
    wall_x = SPEC.radius + gap
    pose, v, w = np.array([0.0, 0.0, heading]), 0.0, 0.0
    least = math.inf
    for _ in range(periods):
        goal = to_frame(np.array([[1.2, 0.5]]), (pose[0], pose[1], pose[2]))[0]
        cmd = ctrl.step(Observation(_fan(pose, wall_x), (goal[0], goal[1]), v=v, omega=w))
        assert math.isfinite(cmd.v) and math.isfinite(cmd.omega)
        pose = _advance(pose, cmd.v, cmd.omega, SPEC.period)
        v, w = cmd.v, cmd.omega
        least = min(least, wall_x - pose[0] - SPEC.radius)
    return least


@pytest.mark.parametrize("gap", [0.004, 0.012])
def test_ring_creep_touched_with_the_margin_alone(gap: float) -> None:
    """With the recovery only inside the 1 cm margin, readings projected to 1.5 cm let it touch."""
    assert _drive_at_wall(0.01, gap, "goal", 0.0) < 0.0


@pytest.mark.parametrize("method", ["weighted", "hierarchical", "iwgp", "goal"])
@pytest.mark.parametrize(("gap", "heading"), [(0.004, 0.0), (0.012, 0.0), (0.004, 0.5),
                                              (0.012, 0.5)])
def test_ring_creep_never_touches_with_the_standoff(method: str, gap: float,
                                                    heading: float) -> None:
    """With the derived standoff (the ring) no method touches a wall read inside the ring."""
    assert _drive_at_wall("derived", gap, method, heading) > 0.0


def test_standoff_lets_the_robot_leave_a_wall_beside_it() -> None:
    """A wall beside the robot inside the ring does not stop it: it turns away and drives on."""
    ctrl = Controller(SPEC, "iwgp", "grid", budget=None, inside_margin=RING)
    wall = np.column_stack((np.linspace(-0.3, 1.5, 90), np.full(90, SPEC.radius + 0.005)))
    pose, v, w = np.zeros(3), 0.0, 0.0
    for _ in range(100):
        frame = (float(pose[0]), float(pose[1]), float(pose[2]))
        goal = to_frame(np.array([[1.5, 0.0]]), frame)[0]
        cmd = ctrl.step(Observation(to_frame(wall, frame), (goal[0], goal[1]), v=v, omega=w))
        pose = _advance(pose, cmd.v, cmd.omega, SPEC.period)
        v, w = cmd.v, cmd.omega
        gap = float(np.hypot(*(wall - pose[:2]).T).min()) - SPEC.radius
        assert gap >= 0.005 - 1e-6
    assert pose[0] > 0.2


def _closest_over_stop(v: float, omega: float, points: np.ndarray) -> float:
    """Least distance [m] from the moving centre to ``points`` over one stopping path."""
    stop = float(stopping_distance(v, SPEC))
    if v <= 0 or stop <= 0:
        return float(np.hypot(*points.T).min())
    t = np.linspace(0.0, stop / v, 400)
    x, y, _ = arc_pose(v, omega, t)
    d = np.hypot(points[None, :, 0] - x[:, None], points[None, :, 1] - y[:, None])
    return float(d.min())


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)), min_size=1,
                max_size=12),
       st.floats(-1.5, 1.5), st.sampled_from(["weighted", "hierarchical", "iwgp", "goal"]),
       st.floats(-math.pi, math.pi))
@example(raw=[(0.03125, 0.0546875)], omega=0.0, method="weighted", bearing=0.0)  # on the ring
def test_no_command_closes_on_a_point_in_the_zone(raw: list[tuple[float, float]],
                                                   omega: float, method: str,
                                                   bearing: float) -> None:
    """From standing, no returned command brings a point nearer than the nearest zone point."""
    ctrl = Controller(SPEC, method, "grid", budget=None, inside_margin=RING)
    goal = (2.0 * math.cos(bearing), 2.0 * math.sin(bearing))
    cmd = ctrl.step(Observation(np.array(raw), goal, v=0.0, omega=omega))
    pts = project_inside(np.array(raw), SPEC.radius + RING)
    dist = np.hypot(*pts.T)
    if not (dist <= SPEC.radius + RING).any():
        return
    assert _closest_over_stop(cmd.v, cmd.omega, pts) >= dist.min() - 1e-6


def test_filter_zone_reaches_the_standoff() -> None:
    """A point between margin and standoff is an intruder with the standoff, not without."""
    spec = RobotSpec(radius=0.09, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                     period=0.05)
    p = np.array([[0.093, 0.0]])
    assert SafetyFilter(spec, margin=0.01).intruders(p).shape[0] == 0
    assert SafetyFilter(spec, margin=0.01, standoff=0.015).intruders(p).shape[0] == 1


def test_derived_standoff_and_bad_input() -> None:
    """The derived standoff is the projection's margin, at least the safety margin."""
    assert derived_standoff(0.01, 0.015) == 0.015
    assert derived_standoff(0.01, None) == 0.01
    assert zone_extent(0.01, 0.002, None) == 0.01
    with pytest.raises(ConfigError, match="standoff"):
        zone_extent(0.01, "wide", None)
    with pytest.raises(ConfigError, match="standoff"):
        Controller(SPEC, "iwgp", standoff=-1.0)
