"""Contacts on the generated safety evaluation set (issue 12), every contact classified.

Runs the safety set (``mobo.lab.splits.safety_worlds``: rubble, thin posts, bent corridors,
U pockets, walls with gaps at the reserved world seeds 200000+) x methods x guides
(reactive ``none`` and ``map``) x plants with the grid back end and each plant's default
preset, and prints per plant, guide and method: episodes with a contact (%), success (%),
stuck (%), and the contacts split into 'seen' (a return of the touched obstacle was observed
before the contact: a controller defect) and 'never seen' (a sensing limit), the latter by
why (outside the sensor fan, a post thinner than the ray spacing at range, other). The
classification is :func:`mobo.lab.contacts.classify_contacts`. ``--json`` writes every
record (with its ``contacts``) atomically.

``--train-seeds`` runs the same templates at training seeds (1000 + i): the worlds the
safety rules are studied and chosen on; the reserved set is only ever reported.

Usage (from the repository root, so that this tree's mobo is imported)::

    PYTHONPATH=. python solvers/safety_worlds.py --worlds-per-template 8 --jobs 2 \
        --json /tmp/safety.json
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from collections import defaultdict
from contextlib import closing
from typing import Any

from mobo.control.catalogue import parse_methods
from mobo.exceptions import ConfigError
from mobo.lab.compare import DEFAULT_METHODS
from mobo.lab.contacts import classified_record
from mobo.lab.files import atomic_write_json, check_output
from mobo.lab.pool import imap_unordered
from mobo.lab.splits import (
    SAFETY_TEMPLATES,
    SAFETY_WORLDS_PER_TEMPLATE,
    TRAIN_SEEDS,
    World,
    safety_worlds,
    split_jobs,
)
from mobo.sim.loop import GUIDE_MODES

#: The fan of the safety templates' sensor (15 rays over 120 deg, 0.8 m): half its width
#: [rad] and its ray spacing at range [m], to say why an unseen obstacle was missed.
HALF_FOV = math.radians(60.0)
RAY_GAP = 0.8 * math.radians(120.0) / 14


def training_safety_worlds(per_template: int) -> list[World]:
    """The safety templates at training seeds ``TRAIN_SEEDS.start + i``, i < ``per_template``.

    The worlds to study and tune the safety rules on: the same generators as the reserved set,
    none of its seeds (world seed = episode seed, as in :func:`safety_worlds`).
    """
    n = int(per_template)
    if not 1 <= n <= len(TRAIN_SEEDS):
        raise ConfigError("worlds_per_template", f"must be in [1, {len(TRAIN_SEEDS)}], got {n}")
    return [World(t, TRAIN_SEEDS.start + i, TRAIN_SEEDS.start + i)
            for t in SAFETY_TEMPLATES for i in range(n)]


def jobs_for(args: argparse.Namespace) -> list[Any]:
    """Every world x method x plant x guide as :class:`~mobo.lab.compare.Job` s."""
    pick = training_safety_worlds if args.train_seeds else safety_worlds
    worlds = pick(args.worlds_per_template)
    if args.first is not None:
        worlds = worlds[:args.first]
    out = []
    for plant in args.plants.split(","):
        for guide in args.guides.split(","):
            for j in split_jobs(worlds, parse_methods(args.methods), plant, "grid",
                                args.time_limit):
                extra = {} if guide == "none" else {"guide": GUIDE_MODES[guide]}
                if args.memory:
                    extra["memory"] = dict(args.memory)
                out.append(dataclasses.replace(j, options={**j.options, **extra}))
    return out


def memory_field(text: str) -> tuple[str, float | int | bool]:
    """``FIELD=VALUE`` of ``--memory`` as (field, finite number; an integer for digits;
    ``true`` / ``false`` for a switch)."""
    name, sep, value = text.partition("=")
    if sep and name.strip() and value.strip().lower() in ("true", "false"):
        return name.strip(), value.strip().lower() == "true"
    number: float | int
    try:
        number = int(value) if value.strip().isdigit() else float(value)
    except ValueError:
        number = math.nan
    if not sep or not name.strip() or not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"need FIELD=NUMBER, got {text!r}")
    return name.strip(), number


def why(contact: dict[str, Any]) -> str:
    """'seen', or why a never-seen obstacle was missed: 'outside fan', 'thin post', 'other'."""
    if contact["seen"]:
        return "seen"
    if abs(contact["bearing"]) > HALF_FOV:
        return "never seen: outside fan"
    if contact["size"] is not None and 2 * contact["size"] < RAY_GAP:
        return "never seen: thin post"
    return "never seen: other"


def table(records: list[dict[str, Any]]) -> str:
    """Markdown rows per plant, guide and method: contact, success, stuck, classification."""
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        guide = {None: "none", "always": "map", "stalled": "map-stalled"}.get(r["guide"],
                                                                             str(r["guide"]))
        groups[(r["plant"], guide, r["method"])].append(r)
    lines = ["| plant | guide | method | episodes | contact % | success % | stuck % | "
             "contacts | seen | never seen: outside fan | thin post | other |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (plant, guide, method), rs in groups.items():
        n = len(rs)
        kinds = [why(c) for r in rs for c in r["contacts"]]
        pct = [100.0 * sum(bool(r[k]) for r in rs) / n for k in ("collided", "success", "stuck")]
        lines.append(f"| {plant} | {guide} | {method} | {n} | {pct[0]:.1f} | {pct[1]:.1f} | "
                     f"{pct[2]:.1f} | {len(kinds)} | {kinds.count('seen')} | "
                     f"{kinds.count('never seen: outside fan')} | "
                     f"{kinds.count('never seen: thin post')} | "
                     f"{kinds.count('never seen: other')} |")
    return "\n".join(lines)


def run(jobs: list[Any], n_jobs: int, json_out: str | None = None) -> list[dict[str, Any]]:
    """The records of ``jobs`` in job order (``n_jobs`` worker processes; 1: inline).

    With ``json_out`` the finished records are also written there (atomically) every ten
    episodes, so a run stopped early keeps what it did.
    """
    out: list[dict[str, Any] | None] = [None] * len(jobs)
    stream = ((i, classified_record(job)) for i, job in enumerate(jobs)) if n_jobs == 1 \
        else imap_unordered(classified_record, jobs, n_jobs)
    with closing(stream):
        for k, (i, rec) in enumerate(stream):
            out[i] = rec
            print(f"\r{k + 1}/{len(jobs)}", end="", file=sys.stderr, flush=True)
            if json_out and (k + 1) % 10 == 0:
                atomic_write_json(json_out, [r for r in out if r is not None])
    print(file=sys.stderr)
    return [r for r in out if r is not None]


def main(argv: list[str] | None = None) -> int:
    """Run the safety set and print the table (and write ``--json``)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--worlds-per-template", type=int, default=SAFETY_WORLDS_PER_TEMPLATE,
                   help="worlds of each of the 5 templates (default: %(default)s = 200 worlds)")
    p.add_argument("--train-seeds", action="store_true",
                   help="the safety templates at training seeds 1000+i instead of the reserved "
                        "seeds (the worlds to study and choose numbers on)")
    p.add_argument("--first", type=int, default=None, metavar="N",
                   help="only the first N worlds of the set (a smoke test)")
    p.add_argument("--methods", default=",".join(DEFAULT_METHODS),
                   help="comma-separated methods (default: %(default)s)")
    p.add_argument("--plants", default="cylinder", help="comma-separated plants (default: "
                                                       "%(default)s; e.g. cylinder,snake)")
    p.add_argument("--guides", default="none,map",
                   help="comma-separated guide modes of mobo compare (default: %(default)s)")
    p.add_argument("--time-limit", type=float, default=None, help="override the limit [s]")
    p.add_argument("--memory", type=memory_field, action="append", default=[],
                   metavar="FIELD=VALUE",
                   help="override one ObstacleMemory parameter of the preset (a number, "
                        "or true/false; repeatable), e.g. clear_width=0.002: the study of a "
                        "memory rule")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    p.add_argument("--json", metavar="OUT", default=None, help="write the records (atomic)")
    p.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    args = p.parse_args(argv)
    if args.json:
        check_output(args.json, "--json", overwrite=args.force)
    jobs = jobs_for(args)
    t0 = time.perf_counter()
    records = run(jobs, max(1, args.jobs), args.json)
    print(f"# safety set: {len(jobs)} episodes, grid back end, "
          f"{time.perf_counter() - t0:.0f} s wall\n")
    print(table(records))
    if args.json:
        atomic_write_json(args.json, records)
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
