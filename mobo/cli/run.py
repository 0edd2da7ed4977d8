"""``mobo run``: one episode, a one-episode summary, and optionally a figure and a GIF."""

from __future__ import annotations

import argparse
import json
from typing import Any

from mobo.cli.options import add_guide_argument, add_solver_argument
from mobo.cli.presets import add_preset_argument, check_preset
from mobo.sim.episode import Episode
from mobo.sim.loop import GUIDE_MODES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``mobo run``."""
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario name or file")
    parser.add_argument("--method", default="iwgp", help="decision method (default: %(default)s)")
    parser.add_argument("--plant", default=None,
                        help="cylinder or snake (default: the scenario's plant)")
    parser.add_argument("--seed", type=int, default=None,
                        help="episode seed (default: the scenario's seed)")
    add_solver_argument(parser)
    parser.add_argument("--time-limit", type=float, default=None,
                        help="override the scenario's time limit [s]")
    parser.add_argument("--plot", metavar="PNG", default=None,
                        help="write the path / weights / scores figure here")
    parser.add_argument("--gif", metavar="GIF", default=None, help="write an animation here")
    parser.add_argument("--outline-every", type=float, default=2.0,
                        help="robot outline interval in the figure [s] (default: %(default)s)")
    parser.add_argument("--json", metavar="OUT", default=None,
                        help="write the full episode (trajectory, commands, ...) as JSON")
    parser.add_argument("--log", metavar="FILE.jsonl", default=None,
                        help="write the per-cycle log (JSON lines: pose, command, weights, "
                             "scores, safety verdict per cycle; docs/logs.md)")
    parser.add_argument("--force", action="store_true",
                        help="overwrite an existing --json or --log file")
    add_guide_argument(parser)
    add_preset_argument(parser, "the plant's, <plant> or <plant>-guided with --guide")


def summary(ep: Episode, rec: dict[str, Any]) -> str:
    """One-episode summary lines (paper units)."""
    def f(v: object, fmt: str) -> str:
        return "-" if v is None else fmt.format(v)

    lines = [
        f"{rec['scenario']}: method {rec['method']}, plant {rec['plant']}, seed {rec['seed']}, "
        f"solver {rec['solver']}" + (f", guide {rec['guide']}" if rec.get("guide") else "")
        + f", preset {ep.options.get('preset')} ({ep.options.get('preset_hash')})",
        f"  outcome        {rec['outcome']} at {rec['time_s']:.2f} s "
        f"(goal distance {rec['goal_distance_m']:.3f} m, {rec['steps']} cycles)",
        f"  A_bz           {f(rec['min_clearance_cm'], '{:.2f}')} cm (smallest clearance)",
        f"  gamma          {rec['avoidance_angle_deg']:.2f} deg (largest heading deviation "
        "from the start-goal line)",
        f"  V_bz           {rec['mean_speed_cms']:.2f} cm/s over {rec['path_length_m']:.2f} m",
        f"  t              {f(rec['decision_ms_median'], '{:.2f}')} ms median, "
        f"{f(rec['decision_ms_p99'], '{:.2f}')} ms p99 per cycle",
        f"  phi            {rec['smoothing_deg']:.3f} deg per cycle",
        f"  contacts       {rec['collisions']}, omega sign changes {rec['oscillations']}",
    ]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run ``mobo run``."""
    from mobo.lab.files import atomic_path, atomic_write_text, check_output
    from mobo.lab.metrics import episode_record
    from mobo.sim.loop import simulate

    outputs = (("--plot", args.plot), ("--gif", args.gif), ("--json", args.json),
               ("--log", args.log))
    for option, path in outputs:
        if path:
            check_output(path, option, overwrite=args.force or option not in ("--json", "--log"))
    check_preset(args.preset)
    record = bool(args.plot or args.gif or args.json)
    log = None
    if args.log:
        from mobo.lab.cyclelog import CycleLog

        log = CycleLog(args.log, overwrite=args.force)
    ep = simulate(args.scenario, method=args.method, plant=args.plant, seed=args.seed,
                  solver=args.solver, record=record, time_limit=args.time_limit,
                  guide=GUIDE_MODES[args.guide], preset=args.preset, log=log)
    rec = episode_record(ep)
    print(summary(ep, rec))
    if args.plot:
        from mobo.lab.plots import plot_episode

        with atomic_path(args.plot) as tmp:
            plot_episode(ep, str(tmp), outline_every=args.outline_every)
        print(f"wrote {args.plot}")
    if args.gif:
        from mobo.lab.plots import animate_episode

        with atomic_path(args.gif) as tmp:
            n = animate_episode(ep, str(tmp))
        print(f"wrote {args.gif} ({n} frames)")
    if args.json:
        atomic_write_text(args.json, json.dumps({"record": rec,
                                                 "episode": ep.to_dict(outlines=True)}))
        print(f"wrote {args.json}")
    if log is not None:
        print(f"wrote {args.log} ({log.written} cycles)")
    return 0
