"""Conformance of every registered back end on recorded cycles (issue 4, part 1).

Parametrised over ``BACKENDS.names()`` x the four methods. The cycles are every
4th of ``tests/regression/cycles.json`` (closed-loop 64-beam scans, 130 cycles);
each is replayed through a :class:`mobo.Controller` with the recorded previous
command, the way ``solvers/compare.py`` replays the scenario cycles.

Gap thresholds (share of decided cycles whose exact objective is within 1e-3 of
the 61 x 91 dense-grid optimum), per back end:

- ``ipopt``, ``sqp``, ``rti``, ``compiled``: 0.99 (the issue's bar; 0.985 since issue 12
  left 98 decided cycles: one miss). These back ends
  claim exactness through the controller's pipeline (NLP or QP step from the
  coarse-grid warm start, exact safeguard, exact polish);
- ``grid``: 0.90 (0.89 since issue 12, see THRESHOLD). The grid back end is exact on its
  own 21 x 31 lattice only; its
  gap to the 61 x 91 reference is a resolution effect (the lattice is 3x coarser
  in each axis), measured at 0.95-1.00 per method on this set.
"""

from __future__ import annotations

import copy
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from mobo import Controller, Observation
from mobo.control.backends import BACKENDS
from mobo.control.backends.base import exact_select
from mobo.control.behaviours import default_behaviours
from mobo.control.geometry import arc_distance
from mobo.control.window import Window
from mobo.types import STATUSES
from tests.conftest import METHOD_NAMES, ROBOT

CYCLES = json.loads((Path(__file__).parents[1] / "regression" / "cycles.json").read_text())[::4]
REF_GRID = (61, 91)
GAP_TOL = 1e-3
#: Required share of decided cycles within GAP_TOL of the dense grid (see the module docstring).
#: (Since the safety filter of issue 12, 98 recorded cycles are decided, not 100+: one
#: cycle is 1.02 %, so the bars allow the same single miss as before.)
THRESHOLD = {"grid": 0.89}
DEFAULT_THRESHOLD = 0.985
UNDECIDED = ("arrived", "blocked")


def backend_names() -> list[str]:
    names = BACKENDS.names()
    if "compiled" in names and shutil.which("gcc") is None:
        names.remove("compiled")  # needs a C compiler
    return names


def observation(c: dict) -> Observation:
    return Observation(points=np.array(c["points"], float).reshape(-1, 2), goal=c["goal"],
                       v=c["v"], omega=c["omega"])


#: The paper's problem (its behaviours, L 0.8 m, the bare radius, no inside projection): the
#: back ends are compared on it, not on the settings Controller derives from the robot.
PAPER = {"sensing_range": 0.8, "safety_margin": 0.0, "inside_margin": None}


def paper_controller(method: str, solver: str) -> Controller:
    """``Controller(ROBOT, method, solver)`` on the paper's problem (:data:`PAPER`)."""
    return Controller(ROBOT, method=method, solver=solver, behaviours=default_behaviours(),
                      method_options={}, **PAPER)


_RUNS: dict[tuple[str, str], list] = {}
_REFS: dict[str, list] = {}


def replay(backend: str, method: str) -> list:
    """(cycle, command, controller, the method as it decided) for every cycle, cached.

    The method is copied after each step: a method with state across cycles
    (``iwgp-scheduled``'s weight filter) judges a cycle by that cycle's objective.
    """
    key = (backend, method)
    if key not in _RUNS:
        ctrl = paper_controller(method, backend)
        out = []
        for c in CYCLES:
            ctrl.previous = tuple(c["prev"])  # replay: the state the recorded cycle started from
            cmd = ctrl.step(observation(c))
            out.append((c, cmd, ctrl, copy.deepcopy(ctrl.method)))
        _RUNS[key] = out
    return _RUNS[key]


def reference(method: str) -> list:
    """Exact scores of the dense-grid optimum per cycle (None if nothing is admissible)."""
    if method not in _REFS:
        ctrl = paper_controller(method, "grid")
        refs = []
        for c in CYCLES:
            ctrl.previous = tuple(c["prev"])
            s, _ = ctrl._situation(observation(c))
            win = Window.around(ROBOT, s.v, s.omega)
            v, w = win.grid(*REF_GRID)
            pv, pw = win.clip(*c["prev"])
            k, _, scores, _ = exact_select(ctrl.method, s, np.append(v, pv), np.append(w, pw))
            refs.append(None if k < 0 else scores[k])
        _REFS[method] = refs
    return _REFS[method]


#: The paper's four methods and the scheduled reading of IWGP (docs/formulation.md).
CONFORMANCE_METHODS = [*METHOD_NAMES, "iwgp-scheduled"]
PAIRS = [(b, m) for b in backend_names() for m in CONFORMANCE_METHODS]


@pytest.mark.parametrize(("backend", "method"), PAIRS)
def test_command_finite_inside_limits_and_window(backend, method):
    """Every command is finite, inside the robot's limits and inside the dynamic window."""
    for c, cmd, *_ in replay(backend, method):
        assert math.isfinite(cmd.v) and math.isfinite(cmd.omega)
        assert 0.0 <= cmd.v <= ROBOT.v_max
        assert -ROBOT.omega_max <= cmd.omega <= ROBOT.omega_max
        win = Window.around(ROBOT, c["v"], c["omega"])
        assert win.v_lo - 1e-12 <= cmd.v <= win.v_hi + 1e-12
        assert win.w_lo - 1e-12 <= cmd.omega <= win.w_hi + 1e-12


@pytest.mark.parametrize(("backend", "method"), PAIRS)
def test_decided_commands_are_exactly_admissible(backend, method):
    """A decided command runs one period and brakes before the obstacle: v T + v^2/2a <= D."""
    for c, cmd, *_ in replay(backend, method):
        if cmd.status in UNDECIDED:
            continue
        pts = np.array(c["points"], float).reshape(-1, 2)
        d = float(arc_distance(cmd.v, cmd.omega, pts, ROBOT.radius, 0.8))
        need = cmd.v * ROBOT.period + cmd.v ** 2 / (2.0 * ROBOT.a_brake)
        assert need <= d + 1e-9, (cmd.v, d, cmd.status)


@pytest.mark.parametrize(("backend", "method"), PAIRS)
def test_status_and_no_fallback(backend, method):
    """Statuses are known, the back end reports its own status, and it rarely falls back."""
    runs = replay(backend, method)
    fallbacks = 0
    for _, cmd, *_ in runs:
        assert cmd.status in STATUSES
        if "backend_status" in cmd.diagnostics:
            assert isinstance(cmd.diagnostics["backend_status"], str)
            assert cmd.diagnostics["backend_time"] >= 0.0
        fallbacks += cmd.status == "fallback"
    assert fallbacks <= 0.01 * len(runs), f"{fallbacks} fallbacks"


@pytest.mark.parametrize(("backend", "method"), PAIRS)
def test_gap_to_dense_grid(backend, method):
    """The share of decided cycles within 1e-3 of the 61 x 91 grid meets the back end's bar."""
    gaps = []
    for (_, cmd, ctrl, decided), ref in zip(replay(backend, method), reference(method),
                                            strict=True):
        if cmd.status in UNDECIDED or ref is None:
            continue
        mine = np.array([cmd.scores[b.name] for b in ctrl.behaviours])
        gaps.append(decided.gap(mine, ref))
    g = np.array(gaps)
    # (98 of the recorded cycles are decided since the safety filter of issue 12 calls the
    # cycles where only turning in place is admissible "blocked")
    assert g.size >= 95
    share = float(np.mean(g <= GAP_TOL))
    bar = THRESHOLD.get(backend, DEFAULT_THRESHOLD)
    assert share >= bar, f"{backend}/{method}: {share:.3f} within 1e-3 (bar {bar}), worst {g.max()}"


@pytest.mark.parametrize("backend", backend_names())
def test_deterministic_after_reset(backend):
    """The same cycles after reset() (and in a fresh controller) give bit-identical commands."""
    seq = CYCLES[:25]

    def run(ctrl):
        ctrl.reset()
        return [(cmd.v, cmd.omega, cmd.status) for cmd in map(ctrl.step, map(observation, seq))]

    a = Controller(ROBOT, method="iwgp", solver=backend)
    first = run(a)
    assert run(a) == first
    assert run(Controller(ROBOT, method="iwgp", solver=backend)) == first
