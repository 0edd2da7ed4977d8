"""mobo's scenarios and plants as a Gymnasium environment (``pip install "mobo[gym]"``).

``import mobo.sim.env`` registers ``"mobo/Navigate-v0"``; then::

    env = gymnasium.make("mobo/Navigate-v0", scenario="corridor", plant="cylinder")
    obs, info = env.reset(seed=3)        # the same seed gives the same episode
    obs, reward, terminated, truncated, info = env.step(np.array([0.1, 0.0]))

(``gymnasium.make("mobo.sim.env:mobo/Navigate-v0", ...)`` imports the module itself: Gymnasium
1.x has no plugin entry points.)

The environment is the closed loop of :func:`mobo.sim.loop.simulate` with the controller
replaced by the agent: the same set-up (``_setup``: world, plant, sensor, preset, observation
stages, end conditions), the same sensor reading (:func:`~mobo.sim.loop.perceive`), the same
physics period (``_advance``) and the same end tests (:class:`~mobo.sim.termination.Termination`).
A policy that returns ``controller.step(env.unwrapped.mobo_observation())`` therefore runs the
episode ``simulate(scenario, controller=controller, seed=seed)`` runs, bit for bit.

Spaces (SI units, robot frame: x forward, y left):

* observation ``Dict``: ``scan`` (B,) ranges [m] of the scenario's sensor along
  :attr:`NavigateEnv.angles` (no return: ``max_range``); ``goal`` (2,) the goal [m];
  ``velocity`` (2,) measured (v [m/s], omega [rad/s]); ``sensor_pose`` (3,) the sensor in the
  robot frame (x [m], y [m], theta [rad]; it moves for the snake's head). ``float32``.
* action ``Box`` (2,) ``float64``: (v [m/s], omega [rad/s]) within ``[min(0, v_min), v_max] x
  [-omega_max, omega_max]`` of :attr:`NavigateEnv.robot`, the :class:`~mobo.types.RobotSpec`
  ``simulate`` gives its controller (the plant's with the preset's ``spec``; clipped into it).
  :meth:`NavigateEnv.mobo_observation` carries the robot's pose, so a controller that backs
  out along its trail (:mod:`mobo.control.recovery`) sees what it sees in ``simulate``.

``terminated``: the episode ended as the rules of :mod:`mobo.sim.termination` say (arrived,
contact with ``stop_on_contact``, stuck); ``truncated``: the scenario's time limit ran out.
``info["outcome"]`` is the :class:`~mobo.sim.termination.Outcome` then (else ``None``).
Reward: the progress toward the goal in the period [m], plus :data:`ARRIVAL_REWARD` on success,
minus :data:`CONTACT_PENALTY` for each contact that began in the period.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

import numpy as np

from mobo.exceptions import ConfigError, MissingDependency

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - exercised without the extra
    raise MissingDependency("mobo.sim.env", "gymnasium", "gym") from e

from mobo.sim.episode import Episode, EpisodeBuilder
from mobo.sim.loop import FROM_PRESET, _advance, _episode, _Loop, _setup, perceive
from mobo.sim.scenario import Scenario
from mobo.sim.stages import Perception, run_stages
from mobo.sim.termination import Outcome
from mobo.types import Command, Observation, point_to_frame

__all__ = ["ARRIVAL_REWARD", "CONTACT_PENALTY", "ENV_ID", "NavigateEnv"]

#: The environment's id in Gymnasium's registry.
ENV_ID = "mobo/Navigate-v0"
#: Reward added when the episode ends as ``"success"``.
ARRIVAL_REWARD = 10.0
#: Reward subtracted for each contact that began during a period.
CONTACT_PENALTY = 10.0
#: Side of the rendered frame [pixels].
FRAME_PIXELS = 480


class _Agent:
    """The loop's controller slot while the agent decides (``_setup`` only calls ``reset``)."""

    behaviours: list[Any] = []

    def reset(self) -> None:
        """Nothing to forget."""


class NavigateEnv(gymnasium.Env[dict[str, Any], np.ndarray]):
    """Drive a mobo plant to the goal of a mobo scenario (the module docstring has the spaces).

    Args:
        scenario: a :class:`~mobo.sim.scenario.Scenario`, or a shipped name or a path.
        plant: plant name; ``None``: the scenario's.
        preset: preset name (``None``: the plant's default, as ``simulate``); it sets the
            observation stages behind :meth:`mobo_observation` and the end conditions.
        time_limit: overrides the scenario's time limit [s] (the truncation).
        stop_on_contact: end at the first contact (default: the preset's; it continues).
        randomize_world: re-expand the scenario's obstacle generators from each episode's seed
            (a different layout per seed); ``False`` keeps the file's layout.
        render_mode: ``None`` or ``"rgb_array"`` (an (H, W, 3) ``uint8`` frame).

    Raises:
        ConfigError: an unknown ``render_mode`` or a bad option (from the loop's set-up).
        ScenarioError, UnknownNameError: from the scenario, plant, sensor or preset lookup.

    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, scenario: Scenario | str | os.PathLike[str] = "corridor",
                 plant: str | None = None, preset: str | None = None,
                 time_limit: float | None = None, stop_on_contact: bool | None = None,
                 randomize_world: bool = False, render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError("render_mode", f"must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._args = (scenario, plant)
        self._kw: dict[str, Any] = dict(
            controller=_Agent(), substeps=None, time_limit=time_limit, guide=False,
            stop_on_contact=FROM_PRESET if stop_on_contact is None else bool(stop_on_contact),
            stuck_time=FROM_PRESET, stuck_distance=FROM_PRESET, world_seed=None,
            inside_margin=FROM_PRESET, voxel=FROM_PRESET, memory=FROM_PRESET, preset=preset)
        self.randomize_world = bool(randomize_world)
        self._loop = self._build(None)
        sensor = self._loop.sensor
        # the controller's spec, as simulate builds it: the plant's with the preset's overrides
        # (the snake's reverse gait: v_min < 0, so the reverse recovery's commands pass)
        spec = dataclasses.replace(self._loop.robot.spec, **self._loop.preset.spec)
        #: beam angles (B,) [rad] of ``obs["scan"]`` in the sensor frame (counter-clockwise)
        self.angles = np.asarray(sensor.angles, float).copy()
        #: the sensor's maximum range [m] (the scan's value for no return)
        self.max_range = float(sensor.max_range)
        #: the controller's limits: the plant's with the preset's ``spec`` overrides (the
        #: action space's bounds; ``spec`` is Gymnasium's EnvSpec)
        self.robot = spec
        #: the plant's name (the scenario's unless ``plant`` was given)
        self.plant = self._loop.scn.plant
        self.observation_space = _observation_space(self.angles.size, self.max_range)
        self._low = np.array([min(0.0, spec.v_min), -spec.omega_max])
        self._high = np.array([spec.v_max, spec.omega_max])
        self.action_space = spaces.Box(self._low, self._high, dtype=np.float64)
        self._trace: EpisodeBuilder | None = None
        self._outcome: Outcome | None = None
        self._k, self._t = 0, 0.0
        self._perceive()

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None,
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode; ``seed`` is the episode seed of ``simulate`` (sensor noise).

        Without a seed the episode seed is drawn from the environment's generator (seeded
        by the last seeded reset), so a seeded sequence of resets is reproducible.
        """
        super().reset(seed=seed, options=options)
        ep_seed = int(seed) if seed is not None else int(self.np_random.integers(2**31))
        self._loop = self._build(ep_seed)
        self._outcome, self._k, self._t = None, 0, 0.0
        lp = self._loop
        self._trace = EpisodeBuilder([], lp.termination.timeout.steps, lp.robot.pose(),
                                     float(lp.robot.clearance()))
        self._perceive()
        return self._observation(), self._info(None)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool,
                                         dict[str, Any]]:
        """Run one control period with ``action`` = (v [m/s], omega [rad/s]).

        Raises:
            ConfigError: ``action`` is not 2 finite numbers.
            RuntimeError: the episode has ended (call :meth:`reset`).

        """
        if self._outcome is not None or self._trace is None:
            raise RuntimeError("the episode has ended or not started: call reset()")
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (2,) or not np.isfinite(a).all():
            raise ConfigError("action", f"must be 2 finite numbers (v, omega), got {action!r}")
        a = np.clip(a, self._low, self._high)
        cmd = Command(float(a[0]), float(a[1]))
        lp, k, p = self._loop, self._k, self._p
        before, n_contacts = self._goal_distance(), len(lp.log.contacts)
        t = _advance(lp, k, cmd, lp.robot.spec.period / lp.n_sub)
        self._trace.period(k, t, self._measured, cmd, p.sensed, None, lp.robot.pose(),
                           float(lp.robot.clearance()))
        self._outcome = lp.termination.check(self._trace.poses, k, lp.log.contacts)
        self._k, self._t = k + 1, t
        self._perceive()
        reward = before - self._goal_distance()
        reward -= CONTACT_PENALTY * (len(lp.log.contacts) - n_contacts)
        if self._outcome == Outcome.SUCCESS:
            reward += ARRIVAL_REWARD
        truncated = self._outcome == Outcome.TIMEOUT
        terminated = self._outcome is not None and not truncated
        return self._observation(), float(reward), terminated, truncated, self._info(
            self._outcome)

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """The current frame as an (H, W, 3) ``uint8`` array (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        return _draw(self._loop, self._p, FRAME_PIXELS)

    # ------------------------------------------------------------------ mobo's view
    def mobo_observation(self) -> Observation:
        """The :class:`~mobo.types.Observation` ``simulate`` gives its controller now.

        The scan's points after the preset's observation stages (inside-body projection, ...),
        the goal in the robot frame and the measured speeds, in float64.
        """
        return self._mobo_obs

    def episode(self) -> Episode:
        """The periods run so far as a :class:`~mobo.sim.episode.Episode` (for ``mobo.lab``)."""
        if self._trace is None:
            raise RuntimeError("no episode yet: call reset()")
        outcome = self._outcome if self._outcome is not None else Outcome.TIMEOUT
        return _episode(self._loop, self._trace, outcome, self._t, "agent", "agent", False)

    # ------------------------------------------------------------------ internals
    def _build(self, seed: int | None) -> _Loop:
        kw = dict(self._kw)
        if self.randomize_world and seed is not None:
            kw["world_seed"] = seed
        scenario, plant = self._args
        return _setup(scenario, "agent", plant, seed, "agent", None, None, kw)

    def _perceive(self) -> None:
        """Read the sensor and run the stages as ``simulate`` does at the start of a period."""
        lp = self._loop
        robot = lp.robot
        pose = robot.pose()
        goal = (lp.scn.goal[0], lp.scn.goal[1])
        raw = perceive(lp.sensor, lp.world.space, pose, robot.sensor_pose(), self._t, goal, True)
        p = run_stages(lp.stages, raw)
        v_m, w_m = robot.velocity()
        self._measured: tuple[float, float] = (float(v_m), float(w_m))
        self._raw: Perception = raw
        self._p: Perception = p
        self._mobo_obs = Observation(p.points, point_to_frame(p.target[0], p.target[1], pose),
                                     float(v_m), float(w_m), pose=pose)

    def _observation(self) -> dict[str, np.ndarray]:
        raw = self._raw
        ranges = np.asarray(raw.ranges, float)
        scan = np.where(ranges <= self.max_range, ranges, self.max_range)
        sx, sy = point_to_frame(raw.sensor_pose[0], raw.sensor_pose[1], raw.pose)
        sth = math.remainder(raw.sensor_pose[2] - raw.pose[2], math.tau)
        return {
            "scan": np.clip(scan, 0.0, self.max_range).astype(np.float32),
            "goal": np.asarray(self._mobo_obs.goal, dtype=np.float32),
            "velocity": np.asarray(self._measured, dtype=np.float32),
            "sensor_pose": np.array([sx, sy, sth], dtype=np.float32),
        }

    def _goal_distance(self) -> float:
        x, y, _ = self._loop.robot.pose()
        gx, gy = self._loop.scn.goal
        return math.hypot(gx - x, gy - y)

    def _info(self, outcome: Outcome | None) -> dict[str, Any]:
        return {"outcome": None if outcome is None else str(outcome), "t": self._t,
                "goal_distance": self._goal_distance(), "contacts": len(self._loop.log.contacts),
                "seed": self._loop.seed}


def _observation_space(beams: int, max_range: float) -> spaces.Dict:
    inf = np.inf
    return spaces.Dict({
        "scan": spaces.Box(0.0, max_range, (beams,), dtype=np.float32),
        "goal": spaces.Box(-inf, inf, (2,), dtype=np.float32),
        "velocity": spaces.Box(-inf, inf, (2,), dtype=np.float32),
        "sensor_pose": spaces.Box(np.array([-inf, -inf, -math.pi], dtype=np.float32),
                                  np.array([inf, inf, math.pi], dtype=np.float32),
                                  dtype=np.float32),
    })


def _draw(lp: _Loop, p: Perception, pixels: int) -> np.ndarray:
    """The world, the robot, the goal and the scan's points as an RGB frame (matplotlib Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon

    fig = Figure(figsize=(pixels / 100, pixels / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    for o in lp.world.obstacles_outline():
        colour = "tab:orange" if o.moving else "0.35"
        if o.kind == "circle":
            ax.add_patch(Circle(tuple(o.xy), o.radius, color=colour))
        else:
            ax.add_patch(Polygon(np.asarray(o.xy), closed=True, color=colour))
    gx, gy = lp.scn.goal
    ax.add_patch(Circle((gx, gy), lp.scn.goal_tolerance, fill=False, color="tab:green"))
    for line in lp.robot.outline():
        xy = np.asarray(line, float)
        ax.plot(xy[:, 0], xy[:, 1], color="tab:blue", lw=1.5)
    x, y, th = p.pose
    pts = np.asarray(p.points, float).reshape(-1, 2)
    c, s = math.cos(th), math.sin(th)
    ax.plot(x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1], ".",
            color="tab:red", ms=3)
    x0, y0, x1, y1 = lp.world.bounds()
    side = max(x1 - x0, y1 - y0)
    ax.set_xlim((x0 + x1 - side) / 2, (x0 + x1 + side) / 2)
    ax.set_ylim((y0 + y1 - side) / 2, (y0 + y1 + side) / 2)
    ax.set_aspect("equal")
    ax.set_axis_off()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="mobo.sim.env:NavigateEnv")
