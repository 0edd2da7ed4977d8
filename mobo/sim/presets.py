"""Presets: every tuned number of the closed loop, named, documented and printable.

A :class:`Preset` holds what the closed loop (:func:`mobo.sim.loop.simulate`) and the BARN
benchmark (:mod:`mobo.lab.barn`) set beyond the library defaults: the behaviours' shapes, the
controller and method options, the plant parameters, the memory and guide parameters, the
observation stages (inside margin, decimation) and the end conditions. Each preset carries a
note for every number saying why it is what it is; ``mobo presets show NAME`` prints them.

``simulate(..., preset=None)`` picks :func:`default_preset_name` for the plant (``cylinder``,
``snake``, their ``-guided`` variants with a guide on; any other plant takes ``cylinder``), so
the default episodes are those of the numbers below. Every episode records the preset's name
and :meth:`Preset.digest` in ``Episode.options["preset"]`` / ``["preset_hash"]``.

Presets are registered in :data:`PRESETS`; ``PRESETS.get(name)`` raises
:class:`~mobo.exceptions.UnknownNameError` with a did-you-mean for an unknown name.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from mobo.registry import Registry
from mobo.sim.plants.gait import SHIPPED as SNAKE_GAIT
from mobo.sim.plants.jackal import JACKAL, JACKAL_RECT
from mobo.sim.plants.snake import DEAD_TIME as SNAKE_DEAD_TIME
from mobo.sim.preset_files import load_preset_files, preset_fields
from mobo.sim.termination import STUCK_DISTANCE, STUCK_TIME

#: Order and names of the paper's behaviours in a preset.
BEHAVIOUR_NAMES = ("forward", "heading", "clearance")
#: Keys printed with their value in degrees as well (the value itself is in radians).
ANGLE_KEYS = ("beta", "fov")


@dataclass(frozen=True)
class Preset:
    """One named set of closed-loop settings (SI units; angles in radians).

    Mappings are copied on construction and must not be changed afterwards.

    Args:
        name: the preset's name.
        description: one line on what it is for.
        behaviours: keyword arguments of the paper's behaviours, per name
            (``forward``, ``heading``, ``clearance``, in that order); unset ones are the
            library defaults.
        controller: keyword arguments of :class:`~mobo.control.controller.Controller`
            (under the caller's ``controller_options``).
        method_options: per-method ``method_options`` of the controller.
        plant_params: plant parameters (under the scenario's and the caller's).
        spec: :class:`~mobo.types.RobotSpec` fields the controller's spec overrides
            (e.g. ``brake_max`` [m/s^2]).
        sensor: parameters of a benchmark's sensor (read by scenario builders such as
            :func:`mobo.lab.barn.barn_scenario`; ``simulate`` reads the scenario's).
        memory: :class:`~mobo.sim.memory.ObstacleMemory` parameters (``memory=True``).
        use_memory: the closed loop keeps an obstacle memory unless the caller says
            ``memory=False`` (``simulate``'s default ``memory``), where the sensor scans.
        guide: guide parameters (``guide=True``): :class:`~mobo.sim.mapping.MapGuide`
            parameters for the scan map, ``lookahead``/``sight`` for a known map.
        inside_margin: readings closer than radius + this [m] move out to that distance
            (``None``: no projection).
        voxel: decimation cell of the readings [m] (0: no decimation).
        recovery: a bare-radius controller steers while a reading is inside the safety
            margin (benchmarks that build their controller read it); a number: the bare
            controller's own margin [m] (``True``: 0).
        stop_on_contact: the first contact ends the episode.
        stuck_time: window of the stuck test [s] (0 disables it).
        stuck_distance: radius of the stuck test [m].
        notes: why each number: dotted key (``"behaviours.heading.beta"``) -> reason.

    """

    name: str
    description: str
    behaviours: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    controller: Mapping[str, Any] = field(default_factory=dict)
    method_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    plant_params: Mapping[str, Any] = field(default_factory=dict)
    spec: Mapping[str, Any] = field(default_factory=dict)
    sensor: Mapping[str, Any] = field(default_factory=dict)
    memory: Mapping[str, Any] = field(default_factory=dict)
    use_memory: bool = False
    guide: Mapping[str, Any] = field(default_factory=dict)
    inside_margin: float | None = 0.01
    voxel: float = 0.0
    recovery: bool | float = False
    stop_on_contact: bool = False
    stuck_time: float = STUCK_TIME
    stuck_distance: float = STUCK_DISTANCE
    notes: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from mobo.exceptions import ConfigError

        unknown = sorted(set(self.behaviours) - set(BEHAVIOUR_NAMES))
        if unknown:
            raise ConfigError(f"preset {self.name}.behaviours",
                              f"unknown behaviour {unknown[0]!r}; known: "
                              f"{', '.join(BEHAVIOUR_NAMES)}")
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, Mapping):
                object.__setattr__(self, f.name, copy.deepcopy(dict(v)))

    def values(self) -> dict[str, Any]:
        """Every setting (not the name, description or notes) as a plain JSON-able dict."""
        return {f.name: copy.deepcopy(getattr(self, f.name)) for f in fields(self)
                if f.name not in ("name", "description", "notes")}

    def digest(self) -> str:
        """A short hash (12 hex digits) of :meth:`values`: equal settings, equal hash."""
        text = json.dumps(self.values(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def make_behaviours(self) -> list[Any]:
        """The paper's three behaviours (forward, heading, clearance) with these settings."""
        from mobo.control.behaviours import Clearance, Forward, Heading

        b = self.behaviours
        return [Forward(**b.get("forward", {})), Heading(**b.get("heading", {})),
                Clearance(**b.get("clearance", {}))]

    def method_options_for(self, method: str) -> dict[str, Any] | None:
        """The ``method_options`` of ``method`` (``None`` when the preset sets none)."""
        o = self.method_options.get(method)
        return None if o is None else dict(o)

    def peer_options_for(self, peer: str) -> dict[str, Any]:
        """A classical peer's own options (:mod:`mobo.control.peers`): its ``method_options``."""
        return dict(self.method_options.get(peer, {}))

    def lines(self) -> list[str]:
        """Every value, one per line as ``key = value``, with its note (``mobo presets show``)."""
        out = [f"# {self.name}: {self.description}", f"# hash {self.digest()}"]
        for key, value in _flatten(self.values()):
            note = self.notes.get(key)
            out.append(f"{key} = {_show(key, value)}" + (f"    # {note}" if note else ""))
        return out


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and v:
            out += _flatten(v, key + ".")
        else:
            out.append((key, v))
    return out


def _show(key: str, v: Any) -> str:
    text = json.dumps(v) if v is None or isinstance(v, bool | Mapping) else repr(v)
    if key.rsplit(".", 1)[-1] in ANGLE_KEYS and isinstance(v, float):
        text += f" ({math.degrees(v):.6g} deg)"
    return text


#: The registry of presets by name.
PRESETS: Registry[Preset] = Registry("preset")


def register(preset: Preset) -> Preset:
    """Add ``preset`` to :data:`PRESETS` under its name and return it."""
    PRESETS.add(preset.name, preset)
    return preset


def get_preset(preset: str | Preset) -> Preset:
    """The preset named ``preset`` (a :class:`Preset` is returned as is).

    Raises:
        UnknownNameError: no preset of that name (the message lists the known ones).

    """
    return preset if isinstance(preset, Preset) else PRESETS.get(preset)


def default_preset_name(plant: str, guided: bool = False) -> str:
    """The preset ``simulate`` uses for ``plant``: ``<plant>[-guided]``, else ``cylinder``."""
    name = f"{plant}-guided" if guided else plant
    return name if name in PRESETS else "cylinder"


# ----------------------------------------------------------------------------- the presets
_LOOP_NOTES = {
    "behaviours.heading.beta": "derived: mobo.control.defaults.HEADING_BETA. Heading "
        "width 90 deg: with aspiration 0.7 the heading is "
        "satisfied within beta*sqrt(1/0.7-1) = 59 deg of the goal bearing; the library's "
        "45 deg (29 deg band) stops the robot in front of every obstacle",
    "method_options.hierarchical.tolerance": "0.01, hand-set on the suite; not the derived "
        "rule (mobo.control.defaults.hierarchical_tolerance: 0.0044, the heading score lost "
        "at 6 deg), kept so the suite's records stay. The library's 0.05 was set for its "
        "steeper heading (T_h = 1 s, beta = 45 deg); with this flatter heading it swallows "
        "every heading difference in the window and the robot circles; 0.01 restores the "
        "angular resolution. On the 40 training worlds (cylinder, grid) this preset solved "
        "25 of the 33 static worlds with 0.01 and 32 with 0.0044 (docs/integration.md)",
    "inside_margin": "a reading inside the body is sensor noise (infrared sigma ~10 cm "
        "at short range); every candidate's clearance would be 0 and the robot would stop",
    "stuck_time": "no progress out of a 10 cm disc for 10 s ends the episode as stuck",
    "stuck_distance": "radius of the stuck test",
    "voxel": "no decimation: the infrared ring returns few points",
    "stop_on_contact": "the suite continues after a contact; success requires none",
}

#: The classical peers' own options in the suite's presets (their ``method_options``).
_PEERS = {"dwa": {"safety_margin": 0.02}, "vfh": {"safety_margin": 0.02}}
_PEER_NOTES = {
    "method_options.dwa.safety_margin": "0.02 m: with the bare radius, readings projected "
        "out of the body (inside_margin) let DWA graze walls by 0.1-0.6 mm in 27/27 suite "
        "runs; 0.02 m removed every static contact (helper measurement, 9 scenarios x 3 "
        "seeds)",
    "method_options.vfh.safety_margin": "0.02 m, as for DWA",
}

#: The controller's options in the suite's presets (issue 12).
_CONTROLLER = {"safety_margin": 0.01}
#: The suite presets' inside projection [m]: beyond the safety margin (issue 12).
INSIDE_MARGIN = 0.015
#: The closed loop's obstacle memory (issue 12): on in the suite's presets.
_MEMORY = {"duration": 3.0, "cell": 0.03, "max_points": 300, "max_range": 0.6,
           "keep_radius": 1.2, "clear_width": 0.01, "clear_margin": 0.10,
           "clear_sigmas": 2.0, "clear_votes": 2}
#: The cylinder's memory: its body is the controller's disc (the snake is seen through its head).
_CYLINDER_MEMORY = {**_MEMORY, "body_slack": 0.002, "duration": 1.5}
_MEMORY_NOTES = {
    "use_memory": "on (issue 12): a 120 deg fan of 15 rays sees a wall only while it is in "
        "front; most suite contacts were beside or behind the sensor fan",
    "memory.duration": "3 s: the time to turn away from a wall and pass it at 0.3 m/s",
    "memory.cell": "3 cm cells: one point per cell bounds the memory (half the disc radius)",
    "memory.max_points": "at most 300 points: bounded cost (the controller keeps its 64 "
        "nearest)",
    "memory.max_range": "0.6 m: returns beyond it are the noisy end of the infrared band",
    "memory.keep_radius": "1.2 m: points farther than the longest free arc that matters "
        "(0.8 m + the disc) are dropped",
    "memory.clear_width": "1 cm: only a ray passing (almost) through a stored point erases "
        "it, so a thin post touched once by a ray stays when the next rays pass beside it",
    "memory.clear_margin": "10 cm: the ray must return at least this far beyond the point",
    "memory.clear_sigmas": "2 sigmas of the sensor's range noise at the point's range "
        "(infrared: 10 cm at 8 cm, 5.6 cm in its band): with the fixed 10 cm alone one noisy "
        "long reading in six erased a real wall point beside the robot (12 of the 23 "
        "static contacts of 40 training worlds x 4 methods, solvers/classify_contacts.py)",
    "memory.clear_votes": "2 (session 8): a point is forgotten only once rays of two "
        "different updates showed it free. A ray grazing a gap's edge or a post's rim "
        "within clear_width of a stored edge point erased it (5 of the 6 reserved-set "
        "contacts and the 1 guided one, solvers/classify_contacts.py); the next pose's rays "
        "rarely graze the same point, while a noise point in free space keeps being crossed. "
        "Safety templates at training seeds (240 reactive episodes, solvers/safety_worlds.py "
        "--train-seeds --memory clear_votes=2): contact episodes 3 -> 0, successes 197 -> "
        "191 of 240 (docs/results.md, 'The six reserved-set contacts classified')",
    "controller.safety_margin": "derived: mobo.control.defaults.safety_margin (a_max T^2/2 "
        "+ 5 mm, whole cm up: 0.01 m for the cylinder and the snake). "
        "1 cm (issue 12): with the bare radius the safety filter's "
        "arcs graze walls by 0.15-0.6 mm (suite, 3 seeds: the plant ramps its speed and turn "
        "rate over the period while the filter assumes the commanded arc from the start, "
        "a_max T^2 / 2 = 0.6 mm, plus range noise); the margin absorbs both, and inside it "
        "the filter only lets the robot recede (mobo.control.safety)",
    "inside_margin": "not the controller's derived projection (mobo.control.defaults."
        "inside_margin: readings inside the body to the margin's edge); the loop's stage does "
        "it (before the memory, the "
        "guide and decimation), so the controller's own projection is off in the loop. "
        "1.5 cm, beyond the 1 cm safety margin: readings inside it move out to "
        "radius + 1.5 cm. The infrared noise at short range puts many readings inside the "
        "margin: with 2 mm (so that the filter's recovery handles them) the robot stalled "
        "beside walls 4-6 cm away (weighted: 0 of 24 suite runs reached the goal with a "
        "receding recovery; 3 of 3 spot checks stuck with the clearance-keeping one). The "
        "projection moves fresh readings only: remembered points stay where they were seen "
        "(projecting them too let the robot creep into walls that read 1.5 cm however close "
        "they were: 11 of 23 static contacts on 40 training worlds, docs/results.md). "
        "The loop passes this margin to the controller as its standoff "
        "(mobo.control.standoff): a fresh reading projected onto the ring is in the safety "
        "filter's recovery zone, so the robot never closes on it (the ring moving with the "
        "robot had let it creep into walls at 4.9 cm/s)",
}

_BODY_NOTE = {
    "memory.body_slack": "2 mm: a remembered point deeper inside the disc was range noise "
        "(the robot occupies that space; a touching obstacle penetrates well under 1 mm). "
        "Noisy short readings inside the braking distance were stored, the robot braked onto "
        "them and then stood still for the memory's 3 s (solvers/classify_contacts.py)",
    "memory.duration": "1.5 s on the cylinder: with the noise-aware clearing a spurious short "
        "return stays until it ages; 3 s stalled the weighted method (45 % success on the "
        "first 20 of training_worlds(40, 0), 55 % with 1.5 s, no contact with either)",
}

_CYLINDER = {
    "forward": {},
    "heading": {"horizon": 0.25, "beta": math.radians(90.0)},
    "clearance": {"aspiration": 0.5},
}

CYLINDER = register(Preset(
    name="cylinder",
    description="the paper's reactive controller on the cylinder robot (Table 1)",
    behaviours=_CYLINDER,
    method_options={"hierarchical": {"tolerance": 0.01}, **_PEERS},
    memory=_CYLINDER_MEMORY, use_memory=True, controller=_CONTROLLER,
    inside_margin=INSIDE_MARGIN,
    notes={**_LOOP_NOTES, **_PEER_NOTES, **_MEMORY_NOTES, **_BODY_NOTE,
           "behaviours.heading.horizon": "derived: mobo.control.defaults.heading_horizon "
               "(20 deg at omega_max 1.5 rad/s = 0.23 s, 5 periods = 0.25 s). 0.25 s: a "
               "short heading horizon turns the robot toward the goal bearing without "
               "over-steering (docs/metrics.md)",
           "behaviours.clearance.aspiration": "the library default: a free arc of 0.4 m is "
               "satisfactory"},
))

CYLINDER_GUIDED = register(Preset(
    name="cylinder-guided",
    description="the cylinder robot with the scan-map guide (mobo run/compare --guide map)",
    behaviours={**_CYLINDER,
                "heading": {"horizon": 0.25, "beta": math.radians(60.0), "aspiration": 0.9}},
    method_options={"hierarchical": {"tolerance": 0.01}, **_PEERS},
    memory=_CYLINDER_MEMORY, use_memory=True, controller=_CONTROLLER,
    inside_margin=INSIDE_MARGIN,
    notes={**CYLINDER.notes,
           "behaviours.heading.beta": "the guide's waypoint is a metre ahead on the path: "
               "with the reactive 59 deg band the robot turns past it and orbits; beta 60 deg "
               "with aspiration 0.9 is satisfied within 20 deg (the BARN setting)",
           "behaviours.heading.aspiration": "see beta: 0.9 narrows the satisfied band to "
               "20 deg"},
))

_SNAKE = {
    "forward": {},
    "heading": {"horizon": 0.5, "beta": math.radians(90.0)},
    "clearance": {"aspiration": 0.7},
}
_SNAKE_NOTES = {
    **_LOOP_NOTES, **_PEER_NOTES, **_MEMORY_NOTES,
    "behaviours.heading.horizon": "derived: mobo.control.defaults.heading_horizon (20 deg "
        "at omega_max 0.69 rad/s = 0.505 s, 10 periods = 0.5 s). 0.5 s: the snake turns at "
        "most 0.69 rad/s and its turn rate lags the gait; a longer horizon asks for gentler "
        "turn rates",
    "behaviours.clearance.aspiration": "0.7 (a free arc of 0.56 m; the library's and the "
        "derived 0.5 is the cylinder's): the turn rate lags the command by about a second, so "
        "the snake asks for more room",
    "controller.window_center": "the measured (gait-cycle averaged) velocity lags the "
        "command by half a gait period: centre the dynamic window on the previous command",
    "plant_params.frame": "the snake is seen through its head (the paper's Fig. 6): the "
        "controller's disc sits where the sensor is and the body follows the head's path",
    "plant_params.radius": "0.18 m (plant default 0.12 m: sway envelope plus margin) absorbs "
        "the head's lateral swing and the lag between commanded and realised turn rate",
    "plant_params.dead_time": "the measured turn-rate lag (first-order time constant) the "
        "controller compensates by planning from the predicted pose (docs/results.md)",
    "guide.engage": "the snake follows shortest paths less well than the cylinder (its body "
        "brushes the obstacles the path hugs): the guide takes over once the robot stalls",
    "controller.standoff": "0: the filter's recovery zone is the safety margin only, not the "
        "projection's 1.5 cm ring (mobo.control.standoff). On 24 training worlds x 4 methods "
        "(mobo compare --split train --plant snake --worlds-per-template 24 --solver grid) "
        "the ring standoff gave the same success (16 %) and more episodes with a contact "
        "(36 % against 30 %): it keeps the head disc off walls, but the snake then turns off "
        "them more and its unplanned body sweeps into them (the body is not in the snake's "
        "plan; docs/formulation.md 3.5-3.6)",
    "spec.v_min": "the reverse gait's calibrated top backward speed (GaitModel.v_min, "
        "k_v_rev f_min = -0.263 m/s, docs/plants.md): the snake backs out along its own "
        "trail when blocked or stuck (mobo.control.recovery)",
}
_SNAKE_PRESET: dict[str, Any] = {
    "behaviours": _SNAKE,
    "controller": {**_CONTROLLER, "window_center": "command", "standoff": 0.0},
    "method_options": {"hierarchical": {"tolerance": 0.01}, **_PEERS},
    "plant_params": {"frame": "head", "radius": 0.18, "dead_time": SNAKE_DEAD_TIME},
    "spec": {"v_min": SNAKE_GAIT.v_min},
    "guide": {"engage": "stalled"},
    "memory": _MEMORY,
    "use_memory": True,
    "inside_margin": INSIDE_MARGIN,
}

SNAKE = register(Preset(
    name="snake", description="the paper's reactive controller on the snake robot (Table 1)",
    notes=_SNAKE_NOTES, **_SNAKE_PRESET,
))

SNAKE_GUIDED = register(Preset(
    name="snake-guided",
    description="the snake with the scan-map guide: the reactive heading (a 20 deg band "
                "makes the lagging snake weave into obstacles)",
    notes={**_SNAKE_NOTES, "behaviours.heading.beta": "the snake keeps the reactive heading "
           "shape with the guide: its turn rate lags and a 20 deg band makes it weave into "
           "obstacles (docs/results.md, 'Acceptance')"},
    **_SNAKE_PRESET,
))

BARN_JACKAL = register(Preset(
    name="barn-jackal",
    description="the BARN benchmark on a Jackal-scale disc robot (docs/barn.md; tuned on "
                "the train split)",
    behaviours={
        "forward": {"aspiration": 0.8},
        "heading": {"horizon": 0.5, "beta": math.radians(60.0), "aspiration": 0.9},
        "clearance": {},
    },
    controller={"sensing_range": 1.5, "safety_margin": 0.03, "budget": None},
    plant_params=JACKAL,
    spec={"brake_max": 0.5},
    sensor={"fov": math.radians(270.0), "beams": 360, "max_range": 3.0, "sigma": 0.01},
    guide={"lookahead": 1.5, "sight": 0.02},
    inside_margin=0.002, voxel=0.05, recovery=True, stop_on_contact=True,
    notes={
        "behaviours.forward.aspiration": "tuned on the train split: keep moving at 80 % of "
            "the speed limit before the goal is in reach",
        "behaviours.heading.beta": "60 deg with aspiration 0.9: satisfied within 20 deg of "
            "the waypoint bearing (tuned on the train split)",
        "behaviours.heading.aspiration": "see beta: 0.9 narrows the satisfied band to 20 deg",
        "behaviours.heading.horizon": "0.5 s (tuned on the train split; the derived "
            "mobo.control.defaults.heading_horizon is 0.2 s: 20 deg at 1.57 rad/s)",
        "controller.sensing_range": "1.5 m of the 3 m laser: the free arcs that matter at "
            "0.5 m/s (2 s of look-ahead; the derived mobo.control.defaults.sensing_range "
            "looks 2.5 s ahead: 1.75 m)",
        "controller.safety_margin": "3 cm of inflation over the 0.25 m disc (the reference "
            "paths keep 5 cm to spare; the derived mobo.control.defaults.safety_margin is "
            "1 cm)",

        "controller.budget": "no wall-clock budget: the same seed gives the same episode",
        "plant_params.radius": "the jackal plant's (mobo.sim.plants.jackal): the Jackal is "
            "0.51 m x 0.43 m; a 0.25 m disc (0.5 m wide, between footprint width and length) "
            "passes every reference path with 5 cm",
        "plant_params.v_max": "the speed limit of the published DWA baseline",
        "spec.brake_max": "half the plant's deceleration: an admissible arc stays admissible "
            "while the robot brakes along a slightly different path",
        "sensor.fov": "the benchmark's 2D laser: 270 deg, 360 beams, 3 m range, 1 cm noise",
        "guide.lookahead": "look-ahead along the known map's shortest path [m]",
        "guide.sight": "the waypoint's straight segment keeps 2 cm beyond the radius",
        "inside_margin": "readings inside the bare radius plus 2 mm (range noise) move out; "
            "the controller's own (derived) projection is off (mobo.lab.barn): the recovery "
            "controller steers out of readings inside the safety margin, which it would hide",
        "voxel": "a laser sees each 15 cm cylinder with many beams: one per 5 cm cell",
        "recovery": "inside its own safety margin every arc of the main controller has zero "
            "free length: a bare-radius controller steers out",
        "stop_on_contact": "the protocol: the first collision ends the run",
        "stuck_time": "a stuck run counts as a timeout in the protocol",
        "stuck_distance": "radius of the stuck test (the suite's)",
    },
))

#: The rectangle's obstacle memory (notes in ``barn-jackal-rect``).
_BARN_MEMORY = {"duration": 30.0, "cell": 0.05, "max_points": 400, "max_range": 2.0,
                "keep_radius": 1.5, "clear_width": 0.01, "clear_margin": 0.05}

#: The rectangle's turn-away rule after a back-out (notes in ``barn-jackal-rect``).
_BARN_DETOUR = {"radius": 0.4, "reach": 1.5, "free": 1.0, "distance": 1.0,
                "spread": math.radians(135.0), "headings": 55, "keep": 4}

BARN_JACKAL_RECT = register(Preset(
    name="barn-jackal-rect",
    description="the BARN benchmark on the Jackal's 0.42 m x 0.33 m rectangle at its 2 m/s "
                "with the challenge's laser (docs/barn.md, 'The Jackal')",
    behaviours=BARN_JACKAL.behaviours,
    controller={"sensing_range": 3.0, "safety_margin": 0.03, "budget": None,
                "recovery": {"detour": _BARN_DETOUR}},
    plant_params=JACKAL_RECT,
    spec={"brake_max": 2.0, "accel_max": 4.9, "v_min": -0.4},
    sensor={"fov": math.radians(270.0), "beams": 720, "max_range": 30.0, "sigma": 0.001},
    memory=_BARN_MEMORY, use_memory=True,
    guide={"lookahead": 1.5, "sight": 0.02, "hit_range": 3.0},
    inside_margin=0.002, voxel=0.05, recovery=0.01, stop_on_contact=True,
    notes={
        **{k: v for k, v in BARN_JACKAL.notes.items() if k.startswith(("behaviours.",
                                                                        "stuck_"))},
        "controller.sensing_range": "3 m: the free arcs that matter at 2 m/s (about 1 s "
            "ahead); the laser sees 30 m (the derived mobo.control.defaults.sensing_range, "
            "2.5 s ahead plus braking, is 6.3 m: twice the points in range per cycle)",
        "controller.safety_margin": "derived: mobo.control.defaults.safety_margin at the "
            "plant's nominal 20 m/s^2 (x (0.05 s)^2 / 2 + 5 mm = 3 cm), around the rectangle "
            "(each edge moved out), as barn-jackal's 3 cm around its disc; kept at 3 cm with "
            "the window's 4.9 m/s^2 traction cap (which would derive 2 cm)",
        "controller.budget": "no wall-clock budget: the same seed gives the same episode",
        "controller.recovery.detour.radius": "0.4 m around where a back-out began is closed "
            "(mobo.control.detour: the heading target turns away from it until the way to "
            "the goal passes no closed place): train A (i % 6 != 0, i % 5 == 1), reactive IWGP, "
            "seed 0: 0.4 m 46/50, 0.6 m 47/50 but train B 44/50 against 46/50 with 0.4 m "
            "(docs/results_barn.md, 'Turning away')",
        "controller.recovery.detour.reach": "1.5 m: the laser sees far, but a detour is a "
            "local escape; its point lies halfway along the free length (a point at the "
            "first obstacle wedged the robot against it, train world 193)",
        "controller.recovery.detour.free": "1.0 m of straight free strip makes a heading "
            "eligible by its bearing (about one back-out distance and a half)",
        "controller.recovery.detour.distance": "a new detour point every 1 m of path while the "
            "way to the goal is still closed",
        "controller.recovery.detour.spread": "the laser's 270 deg field of view",
        "controller.recovery.detour.headings": "5 deg steps over the 270 deg",
        "controller.recovery.detour.keep": "the last 4 dead ends (a pocket is often closed "
            "by two or three back-outs)",
        "plant_params.length": "the Jackal's footprint 0.42 x 0.33 m: the challenge's "
            "costmap_common_params.yaml; the controller plans the rectangle itself "
            "(mobo.lab.barn.planning_footprint: Controller(footprint=Polygon.rectangle(...)); "
            "the peers DWA and VFH+ plan its circumscribed 0.267 m disc)",
        "plant_params.padding": "0 by default; the challenge's costmap pads by 0.1 m "
            "(plant_params.padding = 0.1: a 0.62 x 0.53 m box and planned rectangle)",
        "plant_params.v_max": "2.0 m/s: the Jackal's top speed (jackal_control control.yaml, "
            "Clearpath's spec)",
        "plant_params.accel_max": "20 m/s^2 and alpha_max 25 rad/s^2: jackal_control "
            "control.yaml (the pymunk traction cap, 0.5 g, limits the body to ~4.9 m/s^2)",
        "plant_params.allow_reverse": "the Jackal drives backwards (the disc controller "
            "commands v >= 0)",
        "spec.brake_max": "2 m/s^2: well under the traction cap, so an admissible arc stays "
            "admissible while braking",
        "spec.v_min": "-0.4 m/s: the 2025 BARN challenge winner's back-up speed when its "
            "safety bubble tripped (issue 16); the controller backs out along its own forward "
            "trail when blocked or stuck (mobo.control.recovery, its default RecoverySettings), "
            "the rectangle's exact backward sweep checked against every known point "
            "(mobo.control.safety). Train split, reactive IWGP, seed 0 (docs/results_barn.md): "
            "43 -> 46 of 50 (i % 5 == 1), 30 -> 37 of 50 (i % 5 == 3)",
        "use_memory": "on: the laser's 270 deg leave a 90 deg blind sector behind, into which "
            "the rectangle's rear corners swing when it turns and which it backs into; the "
            "memory keeps what the laser saw before (unseen is not free)",
        "memory.duration": "30 s: BARN is static; points leave by keep_radius, not by age",
        "memory.cell": "5 cm: the scan's decimation cell (voxel)",
        "memory.max_points": "400: bound on cost (at most 130 held on train worlds 58, 111, "
            "201 within keep_radius)",
        "memory.max_range": "2 m: only returns near enough to matter are stored",
        "memory.keep_radius": "1.5 m: beyond the longest stopping path at 2 m/s (1.1 m) plus "
            "the circumradius (0.27 m); farther points are in the laser's view when they matter",
        "memory.clear_width": "1 cm: only a ray passing (almost) through a point erases it",
        "memory.clear_margin": "5 cm: the laser's 1 mm noise needs no more",
        "spec.accel_max": "4.9 m/s^2, the pymunk traction cap (0.5 g) the plant's 20 m/s^2 "
            "ramp cannot exceed: with 20 the window let the controller cut 1 m/s in one period "
            "the body could not follow (test world 66, seed 1: commanded 0.16 m/s, moving "
            "0.83 m/s, then a collision); the physical cap, not a tuned number (seen on a "
            "test-split collision, so reported as such)",
        "sensor.fov": "the challenge's Hokuyo UST-10 (JACKAL_LASER_MODEL=ust10 in its "
            "run.py; jackal_description hokuyo_ust10.urdf.xacro): 270 deg, 720 samples, "
            "0.1-30 m, Gaussian noise stddev 1 mm",
        "guide.hit_range": "the scan map marks returns within 3 m (rays are cleared up to "
            "it): the cost of a map update grows with it",
        "guide.lookahead": "as barn-jackal", "guide.sight": "as barn-jackal",
        "inside_margin": "as barn-jackal", "voxel": "as barn-jackal: 720 beams decimated "
            "to one reading per 5 cm cell",
        "recovery": "as barn-jackal, with a 1 cm margin for the recovery controller (tuned on "
            "the train split, reactive IWGP, 50 worlds i % 5 == 1, seed 0: margin 0 gave 42 "
            "successes and 1 collision (world 121: the bare outline passed a cylinder at 1.6 m/s "
            "seen 2.6 cm away on the 5 cm-decimated scan), 1 cm 43 and none)",
        "stop_on_contact": "the protocol",
    },
))

DEFAULTS = register(Preset(
    name="defaults",
    description="Controller(spec, method, solver) told nothing: every controller setting "
                "derived from the robot (mobo.control.defaults) in the suite's loop",
    memory=_CYLINDER_MEMORY, use_memory=True, inside_margin=None,
    notes={**{k: v for k, v in _MEMORY_NOTES.items() if k.startswith(("memory", "use_"))},
           "memory.body_slack": "2 mm: the suite loop's memory (not the controller) forgets "
               "a remembered point deeper inside the disc (range noise: the robot occupies "
               "that space). Without it the infrared ring's short returns inside the body "
               "piled up in the memory (50-70 points), the controller (then projecting to the "
               "body's edge) saw every heading blocked and the robot stood 7 cm from a post "
               "until the stuck test (20 training worlds x 4 methods, cylinder, grid: 66 % "
               "success without, 88 % with, 0 contacts either way; docs/integration.md)",
           "memory.duration": "1.5 s, the cylinder preset's (measured with it; see "
               "memory.body_slack)",
           "stuck_time": _LOOP_NOTES["stuck_time"],
           "stuck_distance": _LOOP_NOTES["stuck_distance"],
           "inside_margin": "None: no loop stage; the controller projects readings inside the "
               "body itself (mobo.control.defaults.inside_margin)",
           "behaviours": "none: the controller derives them (mobo.control.defaults.behaviours)",
           "controller": "none: sensing range (capped by the sensor's range, which the loop "
               "passes), safety margin, inside projection and method options are derived "
               "(mobo.control.defaults)"},
))


# ----------------------------------------------------------------------------- preset files
#: Names registered from preset files (:mod:`mobo.sim.preset_files`), with their file.
FILE_PRESETS: dict[str, str] = {}


def build_preset_file(data: Mapping[str, Any], where: str) -> Preset:
    """The preset of a parsed preset file (:mod:`mobo.sim.preset_files`), not registered.

    Raises:
        ConfigError: an unknown base, key or value.

    """
    from mobo.exceptions import ConfigError

    base = data.get("base")
    fields_ = None
    if base is not None:
        b = get_preset(str(base))
        fields_ = {**b.values(), "notes": dict(b.notes)}
    try:
        return Preset(**preset_fields(data, fields_, where))
    except TypeError as e:
        raise ConfigError(where, str(e)) from e


def preset_from_file(data: Mapping[str, Any], where: str) -> Preset | None:
    """Build and register the preset of a parsed preset file (``None``: name already read).

    The first file of a name wins (``$MOBO_PRESETS`` before the shipped directory).

    Raises:
        ConfigError: the file redefines a built-in preset, or a bad key or value.

    """
    from mobo.exceptions import ConfigError

    name = str(data.get("name", ""))
    if name in FILE_PRESETS:
        return None
    if name in PRESETS:
        raise ConfigError(f"{where}: name", f"{name!r} is a built-in preset")
    preset = build_preset_file(data, where)
    FILE_PRESETS[name] = where
    return register(preset)


load_preset_files(preset_from_file)
