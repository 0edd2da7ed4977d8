"""The evasion rule (mobo.control.moving.Threat): standing is not safe in a moving path."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mobo.control.controller import Controller
from mobo.control.geometry import arc_pose
from mobo.control.moving import Threat, threat
from mobo.types import Observation, RobotSpec, Status

SPEC = RobotSpec(radius=0.1, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0)


def _rollout_clearance(v: float, w: float, p: np.ndarray, u: np.ndarray, radius: float,
                       horizon: float) -> float:
    """Brute force over 0.5 ms steps: the command kept, the point at ``p + u t``."""
    t = np.arange(0.0, horizon + 1e-9, 5e-4)
    x, y, _ = arc_pose(v, w, t)
    q = p[None, :] + u[None, :] * t[:, None]
    return float(np.hypot(q[:, 0] - x, q[:, 1] - y).min()) - radius


@settings(max_examples=200, deadline=None)
@given(v=st.floats(0.0, 0.3), w=st.floats(-1.5, 1.5), r=st.floats(0.12, 0.6),
       bearing=st.floats(-math.pi, math.pi), speed=st.floats(0.0, 0.29),
       heading=st.floats(-math.pi, math.pi))
def test_clearance_matches_a_rollout(v, w, r, bearing, speed, heading):
    """The time-aware clearance equals a 0.5 ms rollout's to 0.5 mm."""
    p = np.array([r * math.cos(bearing), r * math.sin(bearing)])
    u = speed * np.array([math.cos(heading), math.sin(heading)])
    th = Threat(p[None, :], u[None, :], SPEC.radius)
    got = float(th.clearance(v, w)[0])
    ref = _rollout_clearance(v, w, p, u, SPEC.radius, th.horizon)
    assert abs(got - ref) <= 5e-4


def test_no_threat_when_standing_is_clear():
    """A point whose path stays outside the disc over the horizon is no threat."""
    pts, vel = np.array([[1.0, 0.3]]), np.array([[-0.2, 0.0]])  # passes 0.3 m to the side
    assert threat(pts, vel, SPEC.radius) is None
    assert threat(pts, np.zeros((1, 2)), SPEC.radius) is None


def test_standing_in_a_crossing_path_is_a_threat():
    """A point about to cross the robot's position makes standing inadmissible."""
    pts, vel = np.array([[0.0, 0.2]]), np.array([[0.0, -0.2]])
    th = threat(pts, vel, SPEC.radius)
    assert th is not None
    assert not bool(th.admits(0.0, 0.0)) and not bool(th.admits(0.0, 1.0))


def test_controller_moves_out_of_a_crossing_path():
    """A standing robot with a disc coming from the side drives out rather than standing."""
    arc = np.linspace(-2.6, -0.5, 7)
    ring = np.column_stack((0.08 * np.cos(arc), 0.3 + 0.08 * np.sin(arc)))
    vel = np.tile([0.0, -0.2], (ring.shape[0], 1))
    ctrl = Controller(SPEC, "iwgp", "grid", budget=None)
    cmd = ctrl.step(Observation(ring, (3.0, 0.0), 0.0, 0.0, point_velocities=vel))
    th = threat(ring, vel, ctrl.geometry_spec.radius)
    assert th is not None and cmd.v > 0.0
    assert th.clearance(cmd.v, cmd.omega)[0] > th.clearance(0.0, 0.0)[0]


@settings(max_examples=60, deadline=None)
@given(r=st.floats(0.15, 0.4), bearing=st.floats(-math.pi, math.pi),
       speed=st.floats(0.05, 0.29), heading=st.floats(-math.pi, math.pi),
       v0=st.floats(0.0, 0.3), method=st.sampled_from(["weighted", "iwgp", "goal"]))
def test_command_keeps_predicted_clearance_when_any_can(r, bearing, speed, heading, v0,
                                                        method):
    """Under a threat an ``ok`` command keeps the predicted clearance; any command is finite."""
    p = np.array([[r * math.cos(bearing), r * math.sin(bearing)]])
    u = np.array([[speed * math.cos(heading), speed * math.sin(heading)]])
    ctrl = Controller(SPEC, method, "grid", budget=None)
    cmd = ctrl.step(Observation(p, (3.0, 0.0), v0, 0.0, point_velocities=u))
    assert math.isfinite(cmd.v) and math.isfinite(cmd.omega)
    th = threat(p, u, ctrl.geometry_spec.radius)
    if th is not None and cmd.status in (Status.OK, Status.SATISFICED):
        assert bool(th.admits(cmd.v, cmd.omega))
