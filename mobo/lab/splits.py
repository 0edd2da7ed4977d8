"""Training and held-out test worlds: which episodes tuning may see and which it never sees.

A :class:`World` is one episode's environment: a scenario, the seed of its obstacle
generators (``world_seed``; ``None`` keeps the file's layout) and the episode seed (sensor
noise). The two splits (docs/tuning.md):

* **training** (:func:`training_worlds`): the train-tagged scenarios (``tags = ["train"]``)
  and the generator templates :data:`TEMPLATES`, with world and episode seeds drawn from
  :data:`TRAIN_SEEDS`;
* **test** (:func:`held_out_worlds`): the templates with the fixed seeds
  ``TEST_SEED0, TEST_SEED0 + 1, ...`` (:data:`TEST_WORLDS_PER_TEMPLATE` per template), never
  used by ``mobo tune`` (:func:`check_training` refuses them).

Besides the two splits, the **safety evaluation set** (:func:`safety_worlds`, issue 12): the
generator templates :data:`SAFETY_TEMPLATES` (rubble, thin posts, bent corridors, U pockets,
walls with gaps) at the reserved world seeds :data:`SAFETY_SEEDS`; it is only ever reported,
and :func:`check_training` refuses its templates and seeds.

Seeds below ``TRAIN_SEEDS.start`` are left to the scenario files' own layouts (the suite's
clutter is world seed 7, the cave example 2), so the suite is outside both splits.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mobo.exceptions import ConfigError

#: The generator scenarios both splits draw worlds from, one per generator kind
#: (``clutter``: random circles and boxes; ``cave``: a cellular-automaton cave). Fixed here,
#: not discovered, so that a new shipped scenario never changes the test split.
TEMPLATES = ("clutter", "cave")
#: World and episode seeds of the training split.
TRAIN_SEEDS = range(1_000, 10_000)
#: First seed of the test split; every seed from here on is reserved for testing.
TEST_SEED0 = 100_000
#: Test worlds per template (2 templates x 60 = 120 worlds).
TEST_WORLDS_PER_TEMPLATE = 60
#: Tag of the training scenarios.
TRAIN_TAG = "train"
#: The safety evaluation templates (scenarios/safety_*.toml, tag ``safety``), one per
#: generator kind: rubble (the ``cave`` kind, 0.3 m cells), ``posts``, ``corridor``,
#: ``u_pocket``, ``gaps``. Fixed here, like :data:`TEMPLATES`.
SAFETY_TEMPLATES = ("safety_rubble", "safety_posts", "safety_corridor", "safety_u_pocket",
                    "safety_gaps")
#: World and episode seeds reserved for the safety set (inside the test range, never tuned on).
SAFETY_SEEDS = range(200_000, 210_000)
#: Safety worlds per template (5 templates x 40 = 200 worlds).
SAFETY_WORLDS_PER_TEMPLATE = 40


@dataclass(frozen=True)
class World:
    """One episode's environment.

    Args:
        scenario: scenario name.
        world_seed: seed of the scenario's generators (``None``: the file's layout).
        seed: episode seed (sensor noise and dropouts).

    """

    scenario: str
    world_seed: int | None
    seed: int

    def label(self) -> str:
        """``scenario@world_seed/seed`` (``scenario/seed`` for a fixed layout)."""
        at = "" if self.world_seed is None else f"@{self.world_seed}"
        return f"{self.scenario}{at}/{self.seed}"


def held_out_worlds(per_template: int = TEST_WORLDS_PER_TEMPLATE) -> list[World]:
    """The held-out test split: every template with seeds ``TEST_SEED0 + i``, i < per_template.

    The world seed and the episode seed are the same number. The default is the documented
    split (120 worlds); a smaller ``per_template`` gives its first worlds.
    """
    return [World(t, TEST_SEED0 + i, TEST_SEED0 + i)
            for t in TEMPLATES for i in range(int(per_template))]


def safety_worlds(per_template: int = SAFETY_WORLDS_PER_TEMPLATE) -> list[World]:
    """The safety evaluation set: every safety template with seeds ``SAFETY_SEEDS.start + i``.

    The world seed and the episode seed are the same number, i < ``per_template`` (default:
    the documented 200 worlds; a smaller number gives each template's first worlds).

    Raises:
        ConfigError: ``per_template`` outside 1..len(SAFETY_SEEDS).

    """
    n = int(per_template)
    if not 1 <= n <= len(SAFETY_SEEDS):
        raise ConfigError("worlds_per_template", f"must be in [1, {len(SAFETY_SEEDS)}], got {n}")
    return [World(t, SAFETY_SEEDS.start + i, SAFETY_SEEDS.start + i)
            for t in SAFETY_TEMPLATES for i in range(n)]


def is_safety_seed(seed: int | None) -> bool:
    """Whether ``seed`` is one of the safety set's reserved seeds (:data:`SAFETY_SEEDS`)."""
    return seed is not None and int(seed) in SAFETY_SEEDS


def training_scenarios() -> list[str]:
    """The train-tagged scenario names (sorted)."""
    from mobo.sim.scenario import list_scenarios

    return list_scenarios(tag=TRAIN_TAG)


def _generated(scenario: str) -> bool:
    from mobo.sim.scenario import load_scenario

    return bool(load_scenario(scenario).generators)


def training_worlds(n: int, seed: int = 0, seeds: range = TRAIN_SEEDS,
                    scenarios: Sequence[str] | None = None) -> list[World]:
    """``n`` training worlds, cycling over the training scenarios, seeds drawn with ``seed``.

    Scenario ``i % len(scenarios)`` gets a seed drawn without replacement from ``seeds``; a
    scenario with generators uses it as its world seed too, a fixed layout only as the
    episode seed. The same arguments give the same list.

    Args:
        n: number of worlds (>= 1).
        seed: seed of the draw.
        seeds: the seed range to draw from (must lie inside :data:`TRAIN_SEEDS`).
        scenarios: scenario names (default: the train-tagged ones, then :data:`TEMPLATES`).

    Raises:
        ConfigError: ``n < 1``, too few seeds, or seeds outside the training range.

    """
    if n < 1:
        raise ConfigError("episodes", f"must be >= 1, got {n}")
    check_seed_range(seeds)
    if len(seeds) < n:
        raise ConfigError("world_seeds", f"{len(seeds)} seeds for {n} episodes")
    names = list(scenarios) if scenarios is not None else [*training_scenarios(), *TEMPLATES]
    if not names:
        raise ConfigError("scenarios", "no training scenarios")
    rng = np.random.default_rng(int(seed))
    drawn = rng.choice(len(seeds), size=n, replace=False)
    generated = {s: _generated(s) for s in names}
    out = []
    for i, j in enumerate(drawn):
        s = names[i % len(names)]
        k = int(seeds[int(j)])
        out.append(World(s, k if generated[s] else None, k))
    check_training(out)
    return out


def check_seed_range(seeds: range) -> None:
    """Refuse a seed range that leaves the training range (:data:`TRAIN_SEEDS`).

    Raises:
        ConfigError: ``world_seeds`` names the range and the test seeds it would touch.

    """
    if len(seeds) == 0:
        raise ConfigError("world_seeds", "the seed range is empty")
    lo, hi = min(seeds), max(seeds)
    if lo < TRAIN_SEEDS.start or hi >= TRAIN_SEEDS.stop:
        touches = " (it reaches the held-out test seeds)" if hi >= TEST_SEED0 else ""
        raise ConfigError("world_seeds", f"{lo}-{hi} leaves the training seeds "
                                         f"{TRAIN_SEEDS.start}-{TRAIN_SEEDS.stop - 1}{touches}")


def is_test_seed(seed: int | None) -> bool:
    """Whether ``seed`` belongs to the test split's reserved range (>= :data:`TEST_SEED0`)."""
    return seed is not None and int(seed) >= TEST_SEED0


def check_training(worlds: Iterable[World]) -> None:
    """Refuse worlds tuning must not see: test or safety seeds and templates, other seeds.

    Raises:
        ConfigError: ``world_seeds`` names the first offending world (``scenarios`` for a
            safety template).

    """
    for w in worlds:
        if is_safety_seed(w.world_seed) or is_safety_seed(w.seed):
            raise ConfigError("world_seeds", f"{w.label()} uses a safety evaluation seed "
                                             f"({SAFETY_SEEDS.start}-{SAFETY_SEEDS.stop - 1}); "
                                             "tuning never sees the safety set")
        if w.scenario in SAFETY_TEMPLATES:
            raise ConfigError("scenarios", f"{w.label()}: {w.scenario} is a safety evaluation "
                                           "template; tuning never sees the safety set")
        if is_test_seed(w.world_seed) or is_test_seed(w.seed):
            raise ConfigError("world_seeds", f"{w.label()} uses a held-out test seed "
                                             f"(>= {TEST_SEED0}); tuning never sees the "
                                             "test split (docs/tuning.md)")
        for s in (w.world_seed, w.seed):
            if s is not None and s not in TRAIN_SEEDS:
                raise ConfigError("world_seeds", f"{w.label()}: seed {s} is outside the "
                                                 f"training seeds {TRAIN_SEEDS.start}-"
                                                 f"{TRAIN_SEEDS.stop - 1}")


def split_jobs(worlds: Sequence[World], methods: Sequence[str], plant: str | None = None,
               solver: str = "ipopt", time_limit: float | None = None) -> list[Any]:
    """Every world x method as :class:`~mobo.lab.compare.Job` s (world seed in the options).

    Every method runs on the same worlds with the same seeds, so the outcomes pair up by
    ``(scenario, seed)`` (a paired test across methods).

    Raises:
        UnknownNameError: an unknown scenario, method, solver or plant.

    """
    from mobo.lab.compare import Job
    from mobo.lab.preflight import check_names

    check_names(sorted({w.scenario for w in worlds}), methods, [solver], [plant])
    return [Job(w.scenario, m, plant, w.seed, solver, time_limit,
                options={"world_seed": w.world_seed}) for w in worlds for m in methods]
