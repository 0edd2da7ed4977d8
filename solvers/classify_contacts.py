"""Classify contacts (issue 12): was the obstacle seen before the contact?

Re-simulates the episodes with a contact of a ``mobo compare --json`` file (same scenario,
method, plant, seed, grid back end, default preset) with :func:`mobo.lab.contacts.classified_record`
and prints, per run of negative clearance, the first criterion of this script ('seen' when an
observed point, sensor or memory, lay within radius + 2 cm of the robot's centre at its first
period, observed before it: a controller-side defect; else 'never seen': a sensing limit) and
the stricter one of :func:`mobo.lab.contacts.classify_contacts` (a return of the touched
obstacle itself before the contact). ``solvers/safety_worlds.py`` uses the same classification.

Usage (from the repository root, so that this tree's mobo is imported)::

    PYTHONPATH=. python solvers/classify_contacts.py records.json [SKIP_SCENARIOS,...]
"""
import json
import sys

from mobo.lab.compare import Job
from mobo.lab.contacts import classified_record

SKIP = set(sys.argv[2].split(",")) if len(sys.argv) > 2 else set()

recs = json.load(open(sys.argv[1]))
tot = {"seen": 0, "never seen": 0}
strict = {"seen": 0, "never seen": 0}
for r in recs:
    if not r["collided"] or r["scenario"] in SKIP:
        continue
    job = Job(r["scenario"], r["method"], r["plant"], r["seed"], "grid", None,
              options={"world_seed": r.get("world_seed")})
    contacts = classified_record(job)["contacts"]
    out = ["seen" if c["seen_near"] else "never seen" for c in contacts]
    for c, o in zip(contacts, out, strict=True):
        tot[o] += 1
        strict["seen" if c["seen"] else "never seen"] += 1
    print(r["scenario"], r["method"], r["seed"], r.get("world_seed"), len(contacts), out,
          f"min clearance {r['min_clearance_cm']:.3f} cm", flush=True)
print("TOTAL", tot)
print("TOTAL (a return of the touched obstacle before the contact)", strict)
