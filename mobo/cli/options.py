"""Options shared by several ``mobo`` sub-commands."""

from __future__ import annotations

import argparse

from mobo.control.defaults import DEFAULT_SOLVER
from mobo.sim.loop import GUIDE_MODES


def add_solver_argument(parser: argparse.ArgumentParser) -> None:
    """The ``--solver`` option of ``mobo run`` and ``mobo compare``: the Controller's default.

    The default is :data:`mobo.control.defaults.DEFAULT_SOLVER` (``grid``; README, "Which
    back end"), the one home of the choice.
    """
    parser.add_argument("--solver", default=DEFAULT_SOLVER,
                        help="back end: grid (exact, fast, reproducible), ipopt, sqp, rti, "
                             "compiled (default: %(default)s)")


def add_guide_argument(parser: argparse.ArgumentParser) -> None:
    """The ``--guide`` option shared by ``mobo run`` and ``mobo compare``."""
    parser.add_argument("--guide", choices=sorted(GUIDE_MODES), default="none",
                        help="heading target: 'none' = the goal (the paper's reactive "
                             "controller), 'map' = a waypoint on the shortest path of the "
                             "map built from the robot's scans, 'map-stalled' = the goal "
                             "until progress stalls, then the map (default: %(default)s)")
