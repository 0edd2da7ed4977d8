"""Settings derived from the robot: what ``Controller(robot, method)`` uses when told nothing else.

The one home of these rules (issue 17, item 1). Each is a small function of the
:class:`~mobo.types.RobotSpec` (and of the sensor's range where one is given), so any disc
or polygon robot (seen through its circumscribed disc) gets settings scaled to its own speed,
braking and turn limits instead of the paper's 0.3 m/s cylinder's. The closed loop's presets
(:mod:`mobo.sim.presets`) are thin overrides of these rules: their notes say ``derived:`` where a
value equals a rule's and why where it differs.

The rules, in SI units (metres, seconds, radians):

* sensing/clearance range L (:func:`sensing_range`): the distance covered in
  :data:`LOOK_AHEAD_TIME` at full speed, plus the braking distance, plus the radius; never more
  than the sensor sees;
* safety margin (:func:`safety_margin`): the plant's speed ramp over one period plus a range
  noise allowance, rounded up to whole centimetres;
* inside-body projection (:func:`inside_margin`): readings inside the body move to the safety
  margin's edge;
* heading behaviour (:func:`heading_horizon`, :data:`HEADING_BETA`): the time to turn
  :data:`HEADING_TURN` at full rate, in whole control periods, and a 90 deg wide Pi function;
* priorities (:data:`PRIORITIES`, the hierarchical method's order): clearance, speed, heading;
* method options (:func:`method_options`): the hierarchical stage tolerance for that heading,
  the score lost at a 6 deg heading error (:func:`hierarchical_tolerance`);
* back end (:data:`DEFAULT_SOLVER`): ``grid`` (docs/performance.md, "Which back end").
"""

from __future__ import annotations

import math
from typing import Any

from mobo.control.behaviours import Clearance, Forward, Heading
from mobo.control.behaviours.base import Behaviour
from mobo.types import RobotSpec, positive

__all__ = [
    "DEFAULT_SOLVER", "HEADING_BETA", "HEADING_TURN", "HIERARCHICAL_HEADING_SLACK",
    "LOOK_AHEAD_TIME", "MARGIN_STEP", "METHOD_OPTIONS", "NOISE_ALLOWANCE", "PAPER_SENSING_RANGE",
    "PRIORITIES", "behaviours", "heading_horizon", "hierarchical_tolerance", "inside_margin",
    "method_options", "safety_margin", "sensing_range",
]

#: The back end ``Controller`` and the ``mobo`` commands use unless told otherwise: the exact
#: dense grid (README, "Which back end": 40-80x faster per step than IPOPT and within 1e-3 of
#: its decision on nearly every cycle; reproducible).
DEFAULT_SOLVER = "grid"

#: The paper's clearance range [m] (its infrared sensors' 0.8 m): the classical peers' default
#: and the range :mod:`mobo.lab.metrics` assumes for an episode that names none.
PAPER_SENSING_RANGE = 0.8

#: Look-ahead time [s] of the sensing range: the free arc that matters is what the robot covers
#: in this time at full speed, beyond its braking distance and its body. The paper's 0.8 m
#: infrared range is 2.1 s of travel at the cylinder's 0.3 m/s beyond those; 2.5 s keeps that
#: range (capped by the 0.8 m sensor) for the cylinder and the snake.
LOOK_AHEAD_TIME = 2.5

#: Range noise allowance [m] of the safety margin: a few standard
#: deviations of a lidar's 1-3 mm range noise; the suite's infrared ring is noisier at long
#: range, not within the few centimetres where the margin acts.
NOISE_ALLOWANCE = 0.005

#: Resolution of the derived safety margin [m]: margins are whole centimetres, rounded up.
MARGIN_STEP = 0.01

def inside_margin(safety_margin: float) -> float:
    """Inside-projection margin [m] of a controller whose safety margin is ``safety_margin``.

    Readings inside the body (nearer than the radius: range noise, or an obstacle the robot
    already touches) move out to radius + this (:func:`mobo.control.inside.project_inside`),
    the safety margin's edge: every arc toward them has zero free length there, so the robot
    cannot approach them, and the arcs away stay open. Readings between the body and that
    edge stay where they are (the safety filter lets the robot move along or away from them,
    never closer). Measured on 20 training worlds x 4 methods (cylinder, grid, the
    ``defaults`` preset, ``training_worlds(20, 0)``): 71/80 successes, 0 contacts; moving them
    to the body's edge instead (inside the margin, where the filter lets the robot only
    recede from them): 70/80, 0 contacts, IWGP timing out beside walls; moving every reading
    inside the margin to its edge: 73/80, 0 contacts, but in the IR-SIM example (a 1 mm lidar,
    no reading inside the body) hierarchical then stood at its first wall (timeout, 6.1 m from
    the goal) where this rule arrived in 148 steps (with the paper's priority order; that stand
    was hierarchical's creep, :data:`PRIORITIES`); beyond the margin (the suite presets'
    1.5 cm) the robot creeps into a wall whose readings are a few millimetres away (issue 12).

    Args:
        safety_margin: the controller's safety margin [m] (derived or given).

    Returns:
        The margin [m] over the radius.

    """
    return positive("safety_margin", safety_margin, allow_zero=True)


#: Heading error [rad] the heading behaviour's horizon is the full-rate turning time of: the
#: cylinder's 0.25 s at 1.5 rad/s and the snake's 0.5 s at 0.69 rad/s (the suite presets'
#: horizons, docs/results.md) are both about the time to turn 20 deg.
HEADING_TURN = math.radians(20.0)

#: Width beta [rad] of the heading behaviour's Pi function in the closed loop: with aspiration
#: 0.7 the heading is satisfied within beta * sqrt(1/0.7 - 1) = 59 deg of the goal bearing; the
#: library's 45 deg (a 29 deg band) stops the robot in front of every obstacle.
HEADING_BETA = math.radians(90.0)

#: Heading slack [rad] of the hierarchical method: its stage tolerance is the heading score
#: lost at this heading error (:func:`hierarchical_tolerance`). With the derived heading
#: (T_h = the time to turn :data:`HEADING_TURN` at full rate) a heading error maps to the same
#: fraction of omega_max on every robot, so the rule is one angle for all of them: 6 deg is
#: a turn-rate band of about 0.3 omega_max around the heading stage's best.
HIERARCHICAL_HEADING_SLACK = math.radians(6.0)


def hierarchical_tolerance(beta: float = HEADING_BETA,
                           slack: float = HIERARCHICAL_HEADING_SLACK) -> float:
    """Stage tolerance of the hierarchical method: 1 - 1 / (1 + (slack / beta)^2).

    Each stage keeps the earlier stages within the tolerance of their optima (score units);
    for the heading's Pi function of width ``beta`` that is the score lost at a heading error
    of ``slack``. The library's 0.05 was set for its steeper heading (T_h = 1 s, beta =
    45 deg); with the flat derived heading it admits 20 deg and the robot circles. Measured
    on the 40 training worlds of ``mobo compare --split train`` (cylinder, grid, the
    ``defaults`` preset; successes of the 33 static worlds, all contact-free): tolerance 0.02
    1, 0.01 (9 deg, the earlier rule and the suite presets' value) 22, 0.0075 (8 deg) 30,
    0.005 31, **0.0044 (6 deg) 32**, 0.0025 31, 0.001 23 (10 stuck: the stages tell apart
    commands that differ by noise and the robot stands); the losses at 0.01 were timeouts,
    circling at full speed a metre or two from the goal.

    Args:
        beta: the heading Pi function's width [rad] (default :data:`HEADING_BETA`).
        slack: heading error [rad] the tolerance admits (default
            :data:`HIERARCHICAL_HEADING_SLACK`).

    Returns:
        The tolerance in score units, in (0, 1).

    """
    r = positive("slack", slack) / positive("beta", beta)
    return 1.0 - 1.0 / (1.0 + r * r)


#: Method options that go with the derived heading (per method name; other methods: none):
#: the hierarchical stage tolerance of :func:`hierarchical_tolerance` (0.0044).
METHOD_OPTIONS: dict[str, dict[str, Any]] = {
    "hierarchical": {"tolerance": hierarchical_tolerance()}}


def sensing_range(robot: RobotSpec, sensor_range: float | None = None) -> float:
    """Clearance range L [m]: v_max * LOOK_AHEAD_TIME + v_max^2 / (2 a_brake) + radius.

    Args:
        robot: the robot's limits (``v_max`` [m/s], ``a_brake`` [m/s^2], ``radius`` [m]).
        sensor_range: the sensor's largest range [m] (``None``: unknown, no cap); points
            beyond it are never seen, so a longer L would only count unseen space as free.

    Returns:
        L [m], at most ``sensor_range``.

    """
    v = robot.v_max
    L = v * LOOK_AHEAD_TIME + v * v / (2.0 * robot.a_brake) + robot.radius
    if sensor_range is None:
        return L
    return min(L, positive("sensor_range", sensor_range))


def safety_margin(robot: RobotSpec) -> float:
    """Safety margin [m] over the radius: accel_max T^2 / 2 + NOISE_ALLOWANCE, whole cm up.

    The safety filter assumes the commanded arc from the start of the period while the plant
    ramps its speed over it (at most accel_max T^2 / 2 off, T the control period); the range
    noise allowance covers a reading a few millimetres short. With the bare radius the
    filter's arcs graze walls by 0.15-0.6 mm (issue 12, suite presets).
    """
    raw = robot.accel_max * robot.period ** 2 / 2.0 + NOISE_ALLOWANCE
    return math.ceil(raw / MARGIN_STEP - 1e-9) * MARGIN_STEP


def heading_horizon(robot: RobotSpec) -> float:
    """Heading horizon T_h [s]: the time to turn HEADING_TURN at omega_max, in whole periods.

    The heading behaviour scores the heading error omega T_h - theta_target; over T_h a
    full-rate turn covers HEADING_TURN, so the behaviour tells turn rates apart over the
    window without over-steering. At least one control period.
    """
    periods = max(1, math.floor(HEADING_TURN / robot.omega_max / robot.period + 0.5))
    return periods * robot.period


#: Priorities of the derived behaviours (the hierarchical method serves larger first; no other
#: method reads them): clearance, then speed, then heading. The library's order (clearance,
#: heading, speed; the paper's) leaves speed to the last stage: with the flat derived heading
#: every slow, tight arc keeps the full clearance and a heading near the goal bearing, so in
#: front of an obstacle the robot creeps on them (v of a few cm/s, ``ok``) until the stuck
#: test. Speed second picks the fastest of the fully clear arcs, which lead past the obstacle;
#: the heading then chooses among those. Measured with ``Controller(robot, "hierarchical")``
#: (grid): the 0.2 m / 1 m/s disc with a 360 deg 5 m laser on the first 12 training worlds
#: 3 -> 9 of 10 static worlds (7 stuck before, no contacts either way); the IR-SIM example
#: arrives in 223 steps (before: stood 9.2 m from the goal for 600 steps); 40 training worlds,
#: cylinder (``defaults`` preset): 32 of the 33 static worlds either way, no static contact,
#: but the faster robot meets the moving obstacles of ``train_moving`` more often (contacts in
#: 6 of its 7 worlds, 3 before; moving obstacles are issue 12's). ``mobo tune`` found the same
#: order for the cylinder (tuned-cylinder-hierarchical).
PRIORITIES = {"clearance": 3, "forward": 2, "heading": 1}


def behaviours(robot: RobotSpec) -> list[Behaviour]:
    """The paper's forward, heading and clearance behaviours shaped for ``robot``.

    Forward and clearance keep the library's intervals, weights and aspirations; the
    heading takes :func:`heading_horizon` and :data:`HEADING_BETA` (the library's
    ``Heading()`` stays the paper's Pi function, beta 45 deg, T_h 1 s); the priorities are
    :data:`PRIORITIES`.
    """
    return [Forward(priority=PRIORITIES["forward"]),
            Heading(horizon=heading_horizon(robot), beta=HEADING_BETA,
                    priority=PRIORITIES["heading"]),
            Clearance(priority=PRIORITIES["clearance"])]


def method_options(method: str) -> dict[str, Any]:
    """The ``method_options`` that go with :func:`behaviours` for ``method`` (a copy)."""
    return dict(METHOD_OPTIONS.get(method, {}))
