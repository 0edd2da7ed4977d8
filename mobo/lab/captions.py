"""Table captions: what a table's episodes used beyond the paper (issue 14, item 6).

The paper's controller scores commands with its three behaviours and fuses them; every
table of this project also runs things the paper does not have. :func:`beyond_paper` reads
the episode records and the presets they name and says which, in one line under the table
(``mobo compare`` prints it; docs/make_figures.py writes it under each generated table):

* always: the dynamic window and the safety filter (one period plus braking must stay short
  of every known point, docs/formulation.md section 3);
* per preset: the arrival cap (section 3.1), the safety margin, the inside-body projection,
  the obstacle memory, the plant's dead time and minimum turn radius (the snake), tuned or
  literal settings (``tuned-*`` presets, ``paper``);
* per record: the guide (``--guide``; "privileged" when it reads the known map).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from mobo.exceptions import UnknownNameError

__all__ = ["ALWAYS", "beyond_paper"]

#: What every episode of mobo runs beyond the paper.
ALWAYS = ("dynamic window", "safety filter (one period + braking short of every known point)")


def _preset_parts(name: str) -> list[str]:
    """The additions a preset makes (empty for an unknown name: it may be a user file)."""
    from mobo.sim.presets import get_preset

    try:
        p = get_preset(name)
    except UnknownNameError:
        return [f"preset {name} (not loaded here)"]
    c = p.controller
    parts = []
    if c.get("arrival", True):
        parts.append("arrival cap")
    if c.get("safety_margin"):
        parts.append(f"{100 * float(c['safety_margin']):g} cm safety margin")
    if p.inside_margin is not None:
        parts.append(f"inside-body projection to r + {100 * float(p.inside_margin):g} cm")
    if p.use_memory:
        parts.append("obstacle memory")
    if p.plant_params.get("dead_time"):
        parts.append(f"{float(p.plant_params['dead_time']):g} s dead time")
    if name.startswith("tuned-"):
        parts.append("tuned on training worlds (mobo tune)")
    elif name.startswith("paper"):
        parts.append("the paper's literal behaviour settings")
    else:
        parts.append("hand-set closed-loop settings")
    return parts


def _unique(items: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(items))


def beyond_paper(records: Sequence[Mapping[str, Any]]) -> str:
    """One caption line: what the records' episodes ran beyond the paper.

    Args:
        records: episode records (``preset``, ``guide``, ``plant`` are read).

    Returns:
        ``"Beyond the paper: ..."`` listing :data:`ALWAYS`, each preset's additions (named
        per preset when they differ), the guide modes and the plants' turn limits.
    """
    presets = _unique(str(r["preset"]) for r in records if r.get("preset"))
    by_preset = {p: _preset_parts(p) for p in presets}
    common = [x for x in _unique(x for v in by_preset.values() for x in v)
              if all(x in v for v in by_preset.values())]
    parts = list(ALWAYS) + common
    for p, v in by_preset.items():
        own = [x for x in v if x not in common]
        if own:
            parts.append(f"{p}: {', '.join(own)}")
    guides = _unique(str(r["guide"]) for r in records if r.get("guide"))
    if guides:
        parts.append(f"scan-map guide ({', '.join(guides)})")
    if any(r.get("plant") == "snake" for r in records):
        parts.append("the snake's minimum turn radius in the window")
    return "Beyond the paper: " + "; ".join(parts) + "."
