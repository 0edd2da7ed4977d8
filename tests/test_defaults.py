"""Settings derived from the robot (mobo.control.defaults, issue 17 item 1) on five robots."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mobo import Controller, Observation, RobotSpec
from mobo.control import defaults
from mobo.control.behaviours import Clearance, Forward, Heading
from mobo.control.safety import stopping_distance
from mobo.exceptions import ConfigError

#: (spec, the sensor's range [m] or None): the suite's cylinder and snake (head disc), the
#: BARN Jackal disc (its preset's braking), the Jackal rectangle's circumscribed disc and the
#: IR-SIM example's 0.2 m / 1 m/s disc with a 5 m lidar.
ROBOTS = {
    "cylinder": (RobotSpec(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=0.5,
                           alpha_max=3.0, period=0.05), 0.8),
    "snake": (RobotSpec(radius=0.18, v_max=0.27207, omega_max=0.691236, accel_max=0.2,
                        alpha_max=0.5, period=0.05, min_turn_radius=0.1201457,
                        dead_time=0.7), 0.8),
    "jackal": (RobotSpec(radius=0.25, v_max=0.5, omega_max=1.57, accel_max=1.0,
                         alpha_max=3.0, period=0.05, brake_max=0.5), 3.0),
    "jackal-rect": (RobotSpec(radius=math.hypot(0.21, 0.165), v_max=2.0, omega_max=4.0,
                              accel_max=20.0, alpha_max=25.0, period=0.05, brake_max=2.0),
                    30.0),
    "irsim": (RobotSpec(radius=0.2, v_max=1.0, omega_max=1.0, accel_max=2.0, alpha_max=4.0,
                        period=0.1), 5.0),
}


@pytest.fixture(params=sorted(ROBOTS))
def robot(request):
    return ROBOTS[request.param]


def test_the_filter_can_stop_within_the_sensing_range(robot):
    """From full speed, one period plus braking (the safety filter's) plus the body fit in L."""
    spec, _ = robot
    L = defaults.sensing_range(spec)
    assert float(stopping_distance(spec.v_max, spec)) + spec.radius <= L
    # and L is what the robot covers in the look-ahead time beyond that, not more
    assert L <= float(stopping_distance(spec.v_max, spec)) + spec.radius + \
        spec.v_max * defaults.LOOK_AHEAD_TIME


def test_the_sensor_caps_the_range(robot):
    """The derived L never exceeds what the sensor sees (the suite's 0.8 m infrared: 0.8)."""
    spec, sensor = robot
    L = defaults.sensing_range(spec, sensor)
    assert L <= sensor and L == min(defaults.sensing_range(spec), sensor)
    assert Controller(spec, "iwgp", sensor_range=sensor).sensing_range == L


def test_heading_horizon_turns_the_documented_angle(robot):
    """T_h omega_max is 20 deg to within half a period's turn, in whole control periods."""
    spec, _ = robot
    h = defaults.heading_horizon(spec)
    periods = h / spec.period
    assert abs(periods - round(periods)) < 1e-9 and round(periods) >= 1
    assert abs(h * spec.omega_max - math.radians(20.0)) <= 0.5 * spec.omega_max * spec.period


def test_safety_margin_covers_the_speed_ramp_and_noise(robot):
    """The margin holds a_max T^2 / 2 plus the noise allowance, in whole cm, < 1 cm over it."""
    spec, _ = robot
    m = defaults.safety_margin(spec)
    need = spec.accel_max * spec.period ** 2 / 2 + defaults.NOISE_ALLOWANCE
    assert need <= m + 1e-12 < need + defaults.MARGIN_STEP
    assert abs(m / defaults.MARGIN_STEP - round(m / defaults.MARGIN_STEP)) < 1e-9


def test_controller_alone_takes_the_derived_settings(robot):
    """Controller(robot, method) uses every rule: L, margin, heading, method options, grid."""
    spec, _ = robot
    c = Controller(spec, "hierarchical")
    assert c.solver_name == defaults.DEFAULT_SOLVER == "grid"
    assert c.sensing_range == defaults.sensing_range(spec)
    assert c.safety_margin == defaults.safety_margin(spec)
    heading = next(b for b in c.behaviours if b.name == "heading")
    assert heading.horizon == defaults.heading_horizon(spec)
    assert heading.beta == defaults.HEADING_BETA
    assert c.method.tolerance == defaults.hierarchical_tolerance()
    assert c.inside_distance == spec.radius + defaults.inside_margin(c.safety_margin)
    assert c.inside_distance == spec.radius + c.safety_margin
    assert Controller(spec, "iwgp", safety_margin=0.07).inside_distance == spec.radius + 0.07


def test_controller_alone_drives_to_a_free_goal_and_stops_at_a_wall(robot):
    """Free space: it moves toward the goal; a wall touching the body: it never pushes on."""
    spec, _ = robot
    c = Controller(spec, "iwgp")
    cmd = c.step(Observation(None, (3.0, 0.5), spec.v_max / 2, 0.0))
    assert cmd.v > 0 and cmd.status in ("ok", "satisficed")
    c.reset()
    wall = np.array([[spec.radius + 0.002, y] for y in np.linspace(-1.0, 1.0, 101)])
    cmd = c.step(Observation(wall, (3.0, 0.0), 0.0, 0.0))
    assert cmd.v == 0.0 and math.isfinite(cmd.omega)


def test_a_reading_inside_the_body_moves_to_the_margins_edge():
    """The controller's projection: inside the body -> radius + margin; the ring stays."""
    spec, _ = ROBOTS["irsim"]
    edge = spec.radius + defaults.safety_margin(spec)
    obs = Observation(np.array([[0.05, 0.0], [0.0, 0.1], [0.0, -0.21], [1.0, 1.0]]),
                      (3.0, 0.0), 0.0, 0.0)
    s, _ = Controller(spec, "iwgp")._situation(obs)
    d = np.hypot(s.points[:, 0], s.points[:, 1])
    assert np.allclose(np.sort(d), [0.21, edge, edge, math.sqrt(2)])
    raw, _ = Controller(spec, "iwgp", inside_margin=None)._situation(obs)
    assert np.isclose(np.hypot(raw.points[:, 0], raw.points[:, 1]).min(), 0.05)


def test_inside_a_wall_it_turns_rather_than_freezes():
    """Readings inside the margin (moved to its edge): the robot turns to the open side."""
    spec, _ = ROBOTS["irsim"]
    c = Controller(spec, "weighted")
    # a wall across the front and the right, 1 cm from the body (inside the 2 cm margin),
    # open to the rear left
    wall = np.array([[0.21 * math.cos(a), 0.21 * math.sin(a)] for a in
                     np.linspace(-2.0, 0.3, 80)])
    cmd = c.step(Observation(wall, (3.0, 0.0), 0.0, 0.0))
    assert cmd.status == "blocked" and cmd.v == 0.0 and cmd.omega > 0


def test_unseen_is_not_free_for_the_blocked_recovery():
    """A 120 deg sensor walled in ahead and on the left but for an opening at +37 deg turns
    left, toward what it saw open; all-round it turns toward the open rear on its right,
    which the 120 deg sensor has not seen."""
    spec, _ = ROBOTS["cylinder"]

    def arc(r, a0, a1, n=40):
        return [(r * math.cos(a), r * math.sin(a)) for a in np.linspace(a0, a1, n)]

    pts = np.array(arc(0.3, -1.05, 0.2) + arc(0.6, 0.3, 1.0, 20) + arc(0.3, 1.2, 3.2))
    obs = Observation(pts, (2.0, 0.0), 0.0, 0.0)
    seen = Controller(spec, "weighted", fov=math.radians(120.0), inside_margin=None)
    blind = Controller(spec, "weighted", inside_margin=None)
    w_seen = seen._freest_turn(*_situation_and_window(seen, obs))
    w_blind = blind._freest_turn(*_situation_and_window(blind, obs))
    assert w_seen > 0 > w_blind


def _situation_and_window(c, obs):
    s, _ = c._situation(obs)
    return s, c._window(s)


def test_bad_sensor_settings_name_the_field():
    """fov beyond 360 deg, a negative sensor range, a bad inside margin: ConfigError naming it."""
    spec, _ = ROBOTS["cylinder"]
    for kw, field in (({"fov": 7.0}, "fov"), ({"fov": 0.0}, "fov"),
                      ({"sensor_range": -1.0}, "sensor_range"),
                      ({"inside_margin": "auto"}, "inside_margin"),
                      ({"inside_margin": -0.1}, "inside_margin")):
        with pytest.raises(ConfigError, match=field):
            Controller(spec, "iwgp", **kw)


def test_presets_that_say_derived_hold_the_rules_values():
    """Where a preset's note says "derived", its number equals the rule on the plant's spec."""
    from mobo.sim.presets import get_preset

    cyl, snake = ROBOTS["cylinder"][0], ROBOTS["snake"][0]
    rect = ROBOTS["jackal-rect"][0]
    checks = [
        ("cylinder", "behaviours.heading.horizon",
         get_preset("cylinder").behaviours["heading"]["horizon"], defaults.heading_horizon(cyl)),
        ("snake", "behaviours.heading.horizon",
         get_preset("snake").behaviours["heading"]["horizon"], defaults.heading_horizon(snake)),
        ("cylinder", "behaviours.heading.beta",
         get_preset("cylinder").behaviours["heading"]["beta"], defaults.HEADING_BETA),
        ("cylinder", "controller.safety_margin",
         get_preset("cylinder").controller["safety_margin"], defaults.safety_margin(cyl)),
        ("snake", "controller.safety_margin",
         get_preset("snake").controller["safety_margin"], defaults.safety_margin(snake)),
        ("barn-jackal-rect", "controller.safety_margin",
         get_preset("barn-jackal-rect").controller["safety_margin"],
         defaults.safety_margin(rect)),
    ]
    for name, key, value, rule in checks:
        assert value == rule, (name, key)
        assert get_preset(name).notes[key].startswith("derived:"), (name, key)
    # the suite presets' hand-set hierarchical tolerance is not the rule, and says so
    key = "method_options.hierarchical.tolerance"
    for name in ("cylinder", "snake"):
        pre = get_preset(name)
        assert pre.method_options["hierarchical"]["tolerance"] != defaults.method_options(
            "hierarchical")["tolerance"]
        assert not pre.notes[key].startswith("derived:"), name
        assert "hierarchical_tolerance" in pre.notes[key], name


def test_hierarchical_tolerance_is_the_heading_score_lost_at_the_slack():
    """The derived tolerance is the Pi function's loss at a 6 deg heading error (0.0044)."""
    from mobo.control.behaviours import Heading
    from mobo.control.situation import Candidates

    tol = defaults.method_options("hierarchical")["tolerance"]
    assert tol == pytest.approx(0.004425, abs=1e-6)
    assert tol == defaults.hierarchical_tolerance(defaults.HEADING_BETA,
                                                  defaults.HIERARCHICAL_HEADING_SLACK)
    h = Heading(horizon=1.0, beta=defaults.HEADING_BETA)
    # a turn rate that ends the 1 s horizon 6 deg off a target straight ahead
    cands = Candidates([0.1], [defaults.HIERARCHICAL_HEADING_SLACK],
                       SimpleNamespace(theta_target=0.0))
    assert 1.0 - float(h.evaluate(cands)[0]) == pytest.approx(tol, rel=1e-9)
    assert defaults.hierarchical_tolerance(math.radians(45.0)) > tol  # a steeper Pi loses more
    for bad in ({"slack": 0.0}, {"beta": -1.0}, {"slack": math.nan}):
        with pytest.raises(ConfigError):
            defaults.hierarchical_tolerance(**bad)
    spec, _ = ROBOTS["cylinder"]
    assert Controller(spec, "hierarchical").method.tolerance == tol


def test_defaults_preset_gives_the_bare_controller():
    """The 'defaults' preset's episode runs Controller(spec, method, solver) as derived."""
    from mobo import simulate

    ep = simulate("paper_fig5", method="iwgp", solver="grid", seed=0, record=False,
                  time_limit=1.0, preset="defaults")
    assert ep.options["preset"] == "defaults"
    assert set(ep.options["controller"]) == {"sensor_range", "fov", "budget"}
    heading = [b for b in ep.options["behaviours"] if "heading" in b.lower()]
    assert heading and str(defaults.heading_horizon(ROBOTS["cylinder"][0])) in heading[0]


def test_the_loop_tells_the_controller_its_sensors_field_of_view():
    """simulate passes the scenario sensor's fov (unseen is not free); an all-round one is none."""
    from mobo import simulate
    from mobo.sim.loop import _sensor_fov
    from mobo.sim.scenario import load_scenario
    from mobo.sim.sensors import Laser2D

    ep = simulate("paper_fig5", method="weighted", solver="grid", seed=0, record=False,
                  time_limit=0.5)
    fov = load_scenario("paper_fig5").sensor.params["fov"]
    assert ep.options["controller"]["fov"] == pytest.approx(fov) and fov < 2 * math.pi
    assert _sensor_fov(Laser2D(fov=2 * math.pi, seed=0)) is None
    assert _sensor_fov(Laser2D(fov=math.radians(270.0), seed=0)) == pytest.approx(
        math.radians(270.0))
    assert _sensor_fov(object()) is None


def _drive_past_post(spec, sensor_range, behaviours, steps=400):
    """Unicycle loop: a 6 cm post 0.3 m ahead (1 cm off the line), goal 0.72 m: the end."""
    post, radius, goal = np.array([0.3, 0.012]), 0.06, np.array([0.72, 0.0])
    a = np.linspace(0.0, 2.0 * np.pi, 360, endpoint=False)
    outline = post + radius * np.c_[np.cos(a), np.sin(a)]
    c = Controller(spec, "hierarchical", sensor_range=sensor_range, behaviours=behaviours)
    x = y = th = v = w = 0.0
    for _ in range(steps):
        cs, sn = math.cos(th), math.sin(th)
        d = outline - (x, y)
        pts = np.c_[cs * d[:, 0] + sn * d[:, 1], -sn * d[:, 0] + cs * d[:, 1]]
        g = goal - (x, y)
        if math.hypot(*g) < 0.15:
            return "arrived"
        cmd = c.step(Observation(pts[np.hypot(*pts.T) < sensor_range],
                                 (cs * g[0] + sn * g[1], -sn * g[0] + cs * g[1]), v, w))
        v, w = cmd.v, cmd.omega
        th += w * spec.period
        x, y = x + v * math.cos(th) * spec.period, y + v * math.sin(th) * spec.period
        if math.hypot(x - post[0], y - post[1]) < radius + spec.radius:
            return "contact"
    return "timeout"


def test_hierarchical_serves_speed_before_heading_and_passes_a_post():
    """Derived priorities are clearance > speed > heading; with them hierarchical passes a post
    that the paper's order (speed last) creeps toward until the time runs out."""
    spec, rng = ROBOTS["cylinder"]
    prio = {b.name: b.priority for b in defaults.behaviours(spec)}
    assert prio == defaults.PRIORITIES
    assert prio["clearance"] > prio["forward"] > prio["heading"]
    assert _drive_past_post(spec, rng, None) == "arrived"
    paper_order = [Forward(), Heading(horizon=defaults.heading_horizon(spec),
                                      beta=defaults.HEADING_BETA), Clearance()]
    assert _drive_past_post(spec, rng, paper_order) == "timeout"
