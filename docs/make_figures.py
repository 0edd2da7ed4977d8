"""Generate the tables and figures of docs/results.md.

Usage (from the repository root)::

    python docs/make_figures.py [--seeds 1] [--jobs N] [--solver ipopt] [--plants ...] [--guide]

Runs the shipped suite (``list_scenarios(tag="suite")``) x the four methods x seeds for both
plants, exactly as ``mobo compare --plant PLANT --seeds N`` does (same episodes, same records:
the episodes are deterministic; only the measured decision times differ), writes

* ``docs/figures/records_<plant>.json``: the episode records (``mobo compare --json``),
* ``docs/figures/paths_<plant>.png``: the paths of the four methods on every suite scenario,
* ``docs/figures/<scenario>_iwgp_<plant>.png``: Fig. 5/6-style figures of the IWGP episode on
  paper_fig5 and paper_fig6 with the realised weights and behaviour scores,

(with ``--guide``: the same with the scan-map guide, as ``records_guided_<plant>.json``,
``paths_guided_<plant>.png`` and the blocks ``table1_guided_<plant>``,
``outcomes_guided_<plant>``, ``settings_guided``; no per-episode figures)

and replaces the blocks between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` in
docs/results.md with the generated tables (``table1_<plant>``, ``outcomes_<plant>``,
``paper_table1``, ``settings``).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import re
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

HERE = Path(__file__).resolve().parent
FIG = HERE / "figures"
RESULTS = HERE / "results.md"
METHODS = ("weighted", "hierarchical", "iwgp", "goal")
PLANTS = ("cylinder", "snake")
DETAIL = ("paper_fig5", "paper_fig6")


def _episode(job: tuple[str, str, str, int, str],
             guide: bool = False) -> tuple[tuple, dict, dict | None]:
    from mobo.lab.metrics import episode_record
    from mobo.sim.loop import simulate

    scenario, method, plant, seed, solver = job
    ep = simulate(scenario, method=method, plant=plant, seed=seed, solver=solver, record=True,
                  guide=guide)
    rec = episode_record(ep)
    keep = seed == 0
    ep.outlines = ep.outlines if keep else []
    return job, rec, ep.to_dict(outlines=True) if keep else None


def _replace_block(text: str, name: str, body: str) -> str:
    pat = re.compile(rf"(<!-- BEGIN {name} -->\n).*?(<!-- END {name} -->)", re.S)
    if not pat.search(text):
        print(f"warning: no block {name} in {RESULTS.name}", file=sys.stderr)
        return text
    return pat.sub(lambda m: m.group(1) + body.rstrip() + "\n" + m.group(2), text)


def main() -> None:
    from tqdm import tqdm

    from mobo.lab.captions import beyond_paper
    from mobo.lab.metrics import outcome_matrix_markdown, paper_table1_markdown, table1_markdown
    from mobo.lab.plots import plot_episode, plot_paths
    from mobo.lab.pool import imap_unordered
    from mobo.sim.episode import Episode
    from mobo.sim.scenario import list_scenarios

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--solver", default="ipopt")
    ap.add_argument("--plants", default=",".join(PLANTS))
    ap.add_argument("--guide", action="store_true",
                    help="with the scan-map guide (mobo compare --guide map): writes the "
                         "*_guided_* records, path figures and blocks")
    args = ap.parse_args()
    tag = "guided_" if args.guide else ""
    plants = args.plants.split(",")
    FIG.mkdir(exist_ok=True)
    suite = list_scenarios(tag="suite")
    jobs = [(s, m, p, k, args.solver) for p in plants for s in suite for m in METHODS
            for k in range(args.seeds)]
    recs: dict[tuple, dict] = {}
    eps: dict[tuple, Episode] = {}
    t0 = time.perf_counter()
    run = functools.partial(_episode, guide=args.guide)
    for _, (job, rec, d) in tqdm(imap_unordered(run, jobs, args.jobs), total=len(jobs),
                                 file=sys.stderr, unit="episode"):
        recs[job] = rec
        if d is not None:
            eps[job] = Episode.from_dict(d)
    wall = time.perf_counter() - t0
    text = RESULTS.read_text() if RESULTS.exists() else ""
    import matplotlib.pyplot as plt

    for p in plants:
        rows = [recs[j] for j in jobs if j[2] == p]
        (FIG / f"records_{tag}{p}.json").write_text(json.dumps(rows, indent=1) + "\n")
        md = table1_markdown(rows, extended=True) + "\n\n" + beyond_paper(rows)
        text = _replace_block(text, f"table1_{tag}{p}", md)
        text = _replace_block(text, f"outcomes_{tag}{p}", outcome_matrix_markdown(rows))
        print(f"\n## {p}\n\n{md}\n\n{outcome_matrix_markdown(rows)}")
        ncol = 4
        nrow = (len(suite) + ncol - 1) // ncol
        fig, axs = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.9 * nrow))
        for ax, s in zip(axs.flat, suite, strict=False):
            plot_paths([eps[(s, m, p, 0, args.solver)] for m in METHODS], ax=ax)
        for ax in list(axs.flat)[len(suite):]:
            ax.axis("off")
        fig.suptitle(f"Shipped suite, {p} plant, seed 0: paths of the four methods "
                     f"(x: contact){', scan-map guide' if args.guide else ''}")
        fig.tight_layout()
        fig.savefig(FIG / f"paths_{tag}{p}.png", dpi=80)
        plt.close(fig)
        for s in DETAIL if not args.guide else ():
            if s in suite:
                f = plot_episode(eps[(s, "iwgp", p, 0, args.solver)],
                                 str(FIG / f"{s}_iwgp_{p}.png"), outline_every=2.0)
                plt.close(f)
    if not args.guide:
        text = _replace_block(text, "paper_table1", paper_table1_markdown())
    import pymunk

    settings = (f"Generated by `python docs/make_figures.py --seeds {args.seeds} --solver "
                f"{args.solver} --plants {args.plants}{' --guide' if args.guide else ''}` "
                f"in {wall:.0f} s wall with {args.jobs} worker processes on "
                f"{platform.machine()} ({os.cpu_count()} cores), Python "
                f"{platform.python_version()}, pymunk {pymunk.version}. Seeds "
                f"0..{args.seeds - 1}; the decision times are wall-clock and vary with the "
                "machine load.")
    text = _replace_block(text, f"settings{'_guided' if args.guide else ''}", settings)
    if text:
        RESULTS.write_text(text)
    print(f"\n{len(jobs)} episodes in {wall:.0f} s")


if __name__ == "__main__":
    main()
