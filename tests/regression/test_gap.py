"""The NLP-vs-grid gap on recorded closed-loop cycles (cycles.json, 520 cycles)."""

import json
from pathlib import Path

import numpy as np
import pytest

from mobo import Controller, Observation
from mobo.control.backends.base import exact_select
from mobo.control.behaviours import default_behaviours
from mobo.control.window import Window
from tests.conftest import METHOD_NAMES, ROBOT

CYCLES = json.loads((Path(__file__).parent / "cycles.json").read_text())


def gaps(method: str, solver: str = "ipopt", reference=(61, 91)) -> np.ndarray:
    """Gap of the command's exact objective to a dense grid's optimum, per cycle."""
    # the paper's problem (its behaviours, L 0.8 m, bare radius, no inside projection), not
    # the settings Controller derives from the robot: the recorded cycles' bar is set for it
    ctrl = Controller(ROBOT, method=method, solver=solver, behaviours=default_behaviours(),
                      method_options={}, sensing_range=0.8, safety_margin=0.0,
                      inside_margin=None)
    out = []
    for c in CYCLES:
        obs = Observation(points=np.array(c["points"], float).reshape(-1, 2), goal=c["goal"],
                          v=c["v"], omega=c["omega"])
        ctrl.previous = tuple(c["prev"])
        cmd = ctrl.step(obs)
        if cmd.status in ("arrived", "blocked"):
            continue
        s, _ = ctrl._situation(obs)
        win = Window.around(ROBOT, s.v, s.omega)
        v, w = win.grid(*reference)
        pv, pw = win.clip(*c["prev"])
        k, _, scores, _ = exact_select(ctrl.method, s, np.append(v, pv), np.append(w, pw))
        mine = np.array([cmd.scores[b.name] for b in ctrl.behaviours])
        out.append(ctrl.method.gap(mine, scores[k]))
    return np.array(out)


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_nlp_within_1e3_of_dense_grid_on_99_percent_of_cycles(method):
    """>= 200 recorded cycles; >= 99% have an exact objective within 1e-3 of the 61 x 91 grid."""
    g = gaps(method)
    assert g.size >= 200
    share = float(np.mean(g <= 1e-3))
    assert share >= 0.99, f"{method}: {share:.3f} within 1e-3, worst {g.max():.4f}"
