"""``mobo tune``: the same tuning budget for every decision method (docs/tuning.md).

One optuna study per method x plant (TPE sampler, seeded) searches the method's own
parameters (:data:`SPACES`) plus the shared ones (:data:`SHARED`, :func:`margin_param`: the
safety margin, bounded below by the plant's derived margin). Every trial runs the same
training episodes (:func:`mobo.lab.splits.training_worlds`: train-tagged scenarios and the
generator templates at training seeds; the held-out test seeds are refused), so every method
gets ``trials x episodes`` episodes on the same worlds. A trial's value is :func:`objective`:
success rate minus a contact and a time penalty. The best trial becomes a preset
``tuned-<plant>-<method>`` written as a TOML file (:mod:`mobo.sim.preset_files`) that the preset
registry loads, with the study's provenance.

Studies are resumable: with ``storage`` (``sqlite:///file.db`` or a journal file
``journal:PATH``) a study of the same name continues up to its trial count; the storage
refuses to continue a study run with other settings. Episodes run on the local process
pool (:func:`mobo.lab.compare.run_jobs`). optuna is an optional dependency
(``pip install "mobo[tune]"``); this module imports it only when a study runs.
"""

from __future__ import annotations

import dataclasses
import datetime
import functools
import itertools
import math
import subprocess
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mobo.exceptions import ConfigError, MissingDependency
from mobo.lab.compare import Job, run_jobs
from mobo.lab.splits import TRAIN_SEEDS, World, check_training, training_worlds
from mobo.sim.presets import BEHAVIOUR_NAMES, Preset, default_preset_name, get_preset
from mobo.types import RobotSpec

#: Penalty per episode with a contact (on top of the lost success).
CONTACT_PENALTY = 0.5
#: Penalty per episode for its duration, as a fraction of its time limit; a failed episode
#: is charged the whole limit (a setting that fails fast, stuck at 10 s, is no better than one
#: that fails at the limit: with time_s the snake's all-failing trials were ranked by how early
#: they got stuck).
TIME_PENALTY = 0.1
#: The objective in words (written into every tuned preset's provenance).
OBJECTIVE = (f"mean over the trial's episodes of success - {CONTACT_PENALTY} * collided "
             f"- {TIME_PENALTY} * (time_s if success else time_limit) / time_limit")
#: Name of ``mobo compare --preset``'s choice of each method's tuned preset.
TUNED = "tuned"


def tuned_preset_name(plant: str, method: str) -> str:
    """The name of the tuned preset of ``method`` on ``plant``: ``tuned-<plant>-<method>``."""
    return f"{TUNED}-{plant}-{method}"


# ----------------------------------------------------------------------------- spaces
@dataclass(frozen=True)
class Param:
    """One tuned parameter: a float range (optionally log-scaled) or a list of choices.

    Args:
        name: flat name (the optuna parameter name).
        low: lower bound (floats).
        high: upper bound (floats).
        log: sample on a log scale.
        choices: categorical values (then ``low``/``high`` are unused).
        unit: unit of the value, for the docs [m, s, rad or empty].

    """

    name: str
    low: float = 0.0
    high: float = 1.0
    log: bool = False
    choices: tuple[str, ...] = ()
    unit: str = ""

    def suggest(self, trial: Any) -> Any:
        """Draw the value from an optuna trial."""
        if self.choices:
            return trial.suggest_categorical(self.name, list(self.choices))
        return trial.suggest_float(self.name, self.low, self.high, log=self.log)


@dataclass(frozen=True)
class Space:
    """A method's parameters and how they set the behaviour tables of a preset.

    Args:
        params: the method's own parameters.
        apply: ``apply(values, tables)`` writes the values into the behaviour tables
            (behaviour name -> keyword dict) and returns the method options it sets.
        start: ``start(behaviours, method_options)``: the values of a preset's built
            behaviours (name -> Behaviour) and method options (the inverse of ``apply``).

    """

    params: tuple[Param, ...]
    apply: Callable[[Mapping[str, Any], dict[str, dict[str, Any]]], dict[str, Any]]
    start: Callable[[Mapping[str, Any], Mapping[str, Any]], dict[str, Any]]


#: Parameters of every method: heading width beta and horizon T_h (and the safety margin,
#: whose range depends on the plant: :func:`margin_param`).
SHARED = (
    Param("heading.beta", math.radians(20.0), math.radians(120.0), unit="rad"),
    Param("heading.horizon", 0.05, 1.0, log=True, unit="s"),
)
#: Upper end of the tuned safety margin [m] (the lower end is the plant's derived margin).
MARGIN_HIGH = 0.05


def plant_spec(base: Preset, plant: str) -> RobotSpec:
    """The :class:`~mobo.types.RobotSpec` the closed loop's controller gets on ``plant``.

    The plant built with the preset's ``plant_params``, its spec overridden by the preset's
    ``spec`` (what :func:`mobo.sim.loop.simulate` does; a scenario's own plant params are
    dropped when the plant is replaced, as a study does).
    """
    import pymunk

    from mobo.sim.plants import PLANTS

    robot = PLANTS.get(plant)(pymunk.Space(), pose=(0.0, 0.0, 0.0), **base.plant_params)
    return dataclasses.replace(robot.spec, **base.spec) if base.spec else robot.spec


def margin_param(plant: str, base: Preset | None = None) -> Param:
    """The tuned safety margin of ``plant`` [m]: from the derived rule up to MARGIN_HIGH.

    The lower bound is :func:`mobo.control.defaults.safety_margin` of the plant's spec under
    ``base`` (default: the plant's default preset, the study's base), the one home of that
    rule: a smaller margin lets the filter's arcs graze walls (a tuned 2.7 mm margin gave
    iwgp-scheduled 5 % held-out contacts, issue 14).
    """
    from mobo.control.defaults import safety_margin

    pre = get_preset(default_preset_name(plant)) if base is None else base
    low = safety_margin(plant_spec(pre, plant))
    return Param("safety_margin", low, max(MARGIN_HIGH, low), unit="m")

_ASPIRATIONS = tuple(Param(f"{b}.aspiration", 0.1, 0.95) for b in BEHAVIOUR_NAMES)
#: Priority orders of the hierarchical method (first served first), as ``a>b>c``.
ORDERS = tuple(">".join(p) for p in itertools.permutations(
    ("clearance", "heading", "forward")))


def _aspirations(v: Mapping[str, Any], tables: dict[str, dict[str, Any]]) -> None:
    for b in BEHAVIOUR_NAMES:
        tables[b]["aspiration"] = float(v[f"{b}.aspiration"])


def _apply_weighted(v: Mapping[str, Any], tables: dict[str, dict[str, Any]]) -> dict[str, Any]:
    raw = [float(v[f"{b}.weight"]) for b in BEHAVIOUR_NAMES]
    total = sum(raw)
    for b, w in zip(BEHAVIOUR_NAMES, raw, strict=True):
        # the weighted sum reads only the fixed weight; the interval must contain it
        tables[b].update(weight=w / total, interval=[0.0, 1.0])
    return {}


def _apply_goal(v: Mapping[str, Any], tables: dict[str, dict[str, Any]]) -> dict[str, Any]:
    _aspirations(v, tables)
    return {}


def _apply_hierarchical(v: Mapping[str, Any],
                        tables: dict[str, dict[str, Any]]) -> dict[str, Any]:
    order = str(v["order"]).split(">")
    for rank, b in enumerate(order):
        tables[b]["priority"] = len(order) - rank
    return {"tolerance": float(v["tolerance"])}


def iwgp_intervals(hi: Sequence[float], lo_frac: Sequence[float]) -> list[list[float]]:
    """Weight intervals [lo, hi] with sum(lo) <= 1 <= sum(hi) from unconstrained draws.

    ``lo_i = lo_frac_i * hi_i``; if sum(hi) < 1 every hi is scaled up to sum 1 (each stays
    <= 1), and if sum(lo) > 1 every lo is scaled down to sum 1 (each stays <= its hi), so
    the weight polytope is never empty.
    """
    h = [float(x) for x in hi]
    s = sum(h)
    if s < 1.0:
        h = [x / s for x in h]
    lo = [f * x for f, x in zip(lo_frac, h, strict=True)]
    s = sum(lo)
    if s > 1.0:
        lo = [x / s for x in lo]
    return [[a, b] for a, b in zip(lo, h, strict=True)]


def _apply_iwgp(v: Mapping[str, Any], tables: dict[str, dict[str, Any]]) -> dict[str, Any]:
    intervals = iwgp_intervals([v[f"{b}.high"] for b in BEHAVIOUR_NAMES],
                               [v[f"{b}.low_fraction"] for b in BEHAVIOUR_NAMES])
    for b, (lo, hi) in zip(BEHAVIOUR_NAMES, intervals, strict=True):
        tables[b].update(interval=[lo, hi], weight=0.5 * (lo + hi))
    _aspirations(v, tables)
    return {}


#: The urgencies the scheduled reading of IWGP has a gain for (``Behaviour.urgency``).
SCHEDULED_GAINS = ("clearance", "heading")


def _apply_scheduled(v: Mapping[str, Any], tables: dict[str, dict[str, Any]]) -> dict[str, Any]:
    _aspirations(v, tables)
    return {"time_constant": float(v["time_constant"]),
            "gains": {b: float(v[f"{b}.gain"]) for b in SCHEDULED_GAINS}}


def _start_scheduled(b: Mapping[str, Any], opts: Mapping[str, Any]) -> dict[str, Any]:
    from mobo.control.methods.scheduled import DEFAULT_GAIN, DEFAULT_TIME_CONSTANT

    gains = opts.get("gains") or {}
    return {**_start_aspirations(b, {}),
            "time_constant": opts.get("time_constant", DEFAULT_TIME_CONSTANT),
            **{f"{n}.gain": gains.get(n, DEFAULT_GAIN) for n in SCHEDULED_GAINS}}


def _start_aspirations(b: Mapping[str, Any], _: Mapping[str, Any]) -> dict[str, Any]:
    return {f"{n}.aspiration": b[n].aspiration for n in BEHAVIOUR_NAMES}


def _start_weighted(b: Mapping[str, Any], _: Mapping[str, Any]) -> dict[str, Any]:
    return {f"{n}.weight": b[n].weight for n in BEHAVIOUR_NAMES}


def _start_hierarchical(b: Mapping[str, Any], opts: Mapping[str, Any]) -> dict[str, Any]:
    from mobo.control.methods.hierarchical import DEFAULT_TOLERANCE

    order = sorted(BEHAVIOUR_NAMES, key=lambda n: -b[n].priority)
    return {"order": ">".join(order), "tolerance": opts.get("tolerance", DEFAULT_TOLERANCE)}


def _start_iwgp(b: Mapping[str, Any], _: Mapping[str, Any]) -> dict[str, Any]:
    out = {f"{n}.high": b[n].interval[1] for n in BEHAVIOUR_NAMES}
    out.update({f"{n}.low_fraction": b[n].interval[0] / b[n].interval[1]
                if b[n].interval[1] > 0 else 0.0 for n in BEHAVIOUR_NAMES})
    return {**out, **_start_aspirations(b, {})}


#: Each method's own parameter space. The clearance aspiration is tuned where a method
#: reads aspiration levels (goal, iwgp): the weighted and hierarchical methods never read
#: them, so it would only add a dimension that does nothing.
SPACES: dict[str, Space] = {
    "weighted": Space(tuple(Param(f"{b}.weight", 0.01, 1.0) for b in BEHAVIOUR_NAMES),
                      _apply_weighted, _start_weighted),
    "hierarchical": Space((Param("order", choices=ORDERS),
                           Param("tolerance", 1e-3, 0.2, log=True)), _apply_hierarchical,
                          _start_hierarchical),
    "goal": Space(_ASPIRATIONS, _apply_goal, _start_aspirations),
    "iwgp": Space(tuple(Param(f"{b}.high", 0.05, 1.0) for b in BEHAVIOUR_NAMES)
                  + tuple(Param(f"{b}.low_fraction", 0.0, 1.0) for b in BEHAVIOUR_NAMES)
                  + _ASPIRATIONS, _apply_iwgp, _start_iwgp),
    # the scheduled reading keeps the paper's intervals (the schedule moves inside them)
    "iwgp-scheduled": Space(tuple(Param(f"{b}.gain", 0.25, 4.0, log=True)
                                  for b in SCHEDULED_GAINS)
                            + (Param("time_constant", 0.0, 1.0, unit="s"),) + _ASPIRATIONS,
                            _apply_scheduled, _start_scheduled),
}


def start_values(base: Preset, method: str, plant: str = "cylinder") -> dict[str, Any]:
    """The parameter values of ``base`` itself for ``method`` on ``plant`` (trial 0).

    What the closed loop runs with ``base``: its behaviour tables, or the behaviours the
    controller derives from the plant's spec when it has none
    (:func:`mobo.control.defaults.behaviours`); its method options, or the derived ones;
    its safety margin, or the derived one. Values outside a parameter's range are clipped
    into it, so the first trial is the base preset wherever the ranges allow.
    """
    from mobo.control import defaults

    spec = plant_spec(base, plant)
    made = base.make_behaviours() if base.behaviours else defaults.behaviours(spec)
    built = dict(zip(BEHAVIOUR_NAMES, made, strict=True))
    opts = base.method_options_for(method)
    values = SPACES[method].start(built, defaults.method_options(method) if opts is None
                                  else opts)
    values.update({"heading.beta": built["heading"].beta,
                   "heading.horizon": built["heading"].horizon,
                   "safety_margin": base.controller.get("safety_margin",
                                                        defaults.safety_margin(spec))})
    for p in space(method, plant):
        if not p.choices:
            values[p.name] = min(max(float(values[p.name]), p.low), p.high)
    return values


def space(method: str, plant: str = "cylinder") -> tuple[Param, ...]:
    """Every tuned parameter of ``method`` on ``plant``: its own, :data:`SHARED`, the margin.

    Raises:
        ConfigError: a method without a tuning space (the peers, for instance), or an
            unknown plant.

    """
    if method not in SPACES:
        raise ConfigError("method", f"no tuning space for {method!r}; tunable: "
                                    f"{', '.join(SPACES)}")
    return SPACES[method].params + SHARED + (margin_param(plant),)


def overrides(base: Preset, method: str, values: Mapping[str, Any]) -> dict[str, Any]:
    """The preset-file settings of parameter ``values`` on ``base``.

    Returns whole behaviour tables (the base's keys kept where not tuned), the controller's
    safety margin and the method options the method's space sets.
    """
    tables = {b: dict(base.behaviours.get(b, {})) for b in BEHAVIOUR_NAMES}
    tables["heading"].update(beta=float(values["heading.beta"]),
                             horizon=float(values["heading.horizon"]))
    method_opts = SPACES[method].apply(values, tables)
    out: dict[str, Any] = {"behaviours": tables,
                           "controller": {"safety_margin": float(values["safety_margin"])}}
    if method_opts:
        out["method_options"] = {method: method_opts}
    return out


def candidate(base: Preset, method: str, values: Mapping[str, Any], name: str,
              description: str = "") -> Preset:
    """The :class:`Preset` of parameter ``values`` (a trial's, or the best ones)."""
    o = overrides(base, method, values)
    return Preset(
        name=name, description=description or f"candidate of {method} on {base.name}",
        behaviours={**base.behaviours, **o["behaviours"]},
        controller={**base.controller, **o["controller"]},
        method_options={**base.method_options, **o.get("method_options", {})},
        **{k: v for k, v in base.values().items()
           if k not in ("behaviours", "controller", "method_options")},
        notes=dict(base.notes))


# ----------------------------------------------------------------------------- a study
@dataclass(frozen=True)
class TuneSpec:
    """One study: a method on a plant with a fixed budget on fixed training worlds.

    Args:
        method: decision method.
        plant: plant name (``cylinder`` or ``snake``).
        trials: trials of the study (the study stops there, resumed or not).
        episodes: training episodes per trial (the same worlds in every trial).
        seed: seed of the TPE sampler and of the training-world draw.
        solver: back end of the episodes.
        time_limit: time limit of every episode [s] (``None``: each scenario's).
        world_seeds: the training seed range worlds are drawn from.
        scenarios: training scenarios (default: train-tagged ones and the templates).

    """

    method: str
    plant: str = "cylinder"
    trials: int = 20
    episodes: int = 8
    seed: int = 0
    solver: str = "grid"
    time_limit: float | None = 60.0
    world_seeds: range = TRAIN_SEEDS
    scenarios: tuple[str, ...] | None = None
    worlds: tuple[World, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        space(self.method, self.plant)
        for name in ("trials", "episodes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(name, f"must be an integer >= 1, got {v!r}")
        if self.time_limit is not None and not (math.isfinite(self.time_limit)
                                                and self.time_limit > 0):
            raise ConfigError("time_limit", f"must be > 0 [s], got {self.time_limit!r}")
        if not self.worlds:
            object.__setattr__(self, "worlds", tuple(training_worlds(
                self.episodes, self.seed, self.world_seeds, self.scenarios)))
        check_training(self.worlds)

    @property
    def name(self) -> str:
        """The study's name: ``<plant>-<method>``."""
        return f"{self.plant}-{self.method}"

    @property
    def budget(self) -> int:
        """Episodes of the whole study: trials x episodes."""
        return self.trials * self.episodes

    def settings(self) -> dict[str, Any]:
        """What a resumed study must share with the stored one (JSON-able)."""
        return {"method": self.method, "plant": self.plant, "trials": self.trials,
                "episodes": self.episodes, "seed": self.seed, "solver": self.solver,
                "time_limit": self.time_limit,
                "world_seeds": [self.world_seeds.start, self.world_seeds.stop - 1],
                "worlds": [w.label() for w in self.worlds],
                # the space's ranges: a study stored under other bounds is not continued
                "space": {p.name: list(p.choices) or [p.low, p.high]
                          for p in space(self.method, self.plant)}}


def objective(records: Sequence[Mapping[str, Any]], limits: Sequence[float]) -> float:
    """A trial's value (:data:`OBJECTIVE`): success rate minus contact and time penalties.

    Args:
        records: the trial's episode records.
        limits: each episode's time limit [s].

    """
    if not records:
        return -math.inf
    total = 0.0
    for r, limit in zip(records, limits, strict=True):
        ok = bool(r["success"])
        spent = float(r["time_s"]) if ok else float(limit)
        total += (float(ok) - CONTACT_PENALTY * float(bool(r["collided"]))
                  - TIME_PENALTY * spent / float(limit))
    return total / len(records)


def _jobs(spec: TuneSpec, preset: Preset) -> list[Job]:
    return [Job(w.scenario, spec.method, spec.plant, w.seed, spec.solver, spec.time_limit,
                options={"preset": preset, "world_seed": w.world_seed}) for w in spec.worlds]


def _limits(spec: TuneSpec) -> list[float]:
    from mobo.sim.scenario import load_scenario

    return [spec.time_limit if spec.time_limit is not None
            else load_scenario(w.scenario).time_limit for w in spec.worlds]


def run_trial(spec: TuneSpec, values: Mapping[str, Any], n_jobs: int | None = 1
              ) -> tuple[float, list[dict[str, Any]]]:
    """Run the training episodes of one parameter set; its objective and the records."""
    base = get_preset(default_preset_name(spec.plant))
    preset = candidate(base, spec.method, values, f"trial-{spec.name}")
    records = run_jobs(_jobs(spec, preset), n_jobs, progress=False)
    return objective(records, _limits(spec)), records


def _optuna() -> Any:
    try:
        import optuna
    except ImportError as e:
        raise MissingDependency("mobo tune", "optuna", "tune") from e
    return optuna


def make_storage(storage: str | None) -> Any:
    """An optuna storage from its command-line text.

    ``None``: in memory (not resumable); an RDB URL (``sqlite:///f.db``); ``journal:PATH`` or
    a path ending in ``.log``: a journal file.

    Raises:
        ConfigError: any other text.

    """
    optuna = _optuna()
    if storage is None or "://" in storage:
        return storage
    path = storage.removeprefix("journal:")
    if not (storage.startswith("journal:") or path.endswith(".log")):
        raise ConfigError("storage", f"{storage!r}: give sqlite:///FILE.db, another "
                                     "database URL, or journal:FILE (a journal file)")
    journal = optuna.storages.journal
    backend = getattr(journal, "JournalFileBackend", None) or journal.JournalFileStorage
    return optuna.storages.JournalStorage(backend(path))


def _study(spec: TuneSpec, storage: str | None) -> Any:
    optuna = _optuna()
    study = optuna.create_study(
        study_name=spec.name, storage=make_storage(storage), direction="maximize",
        sampler=optuna.samplers.TPESampler(seed=spec.seed), load_if_exists=True)
    stored = study.user_attrs.get("settings")
    mine = {k: v for k, v in spec.settings().items() if k != "trials"}  # trials may grow
    if stored is None:
        study.set_user_attr("settings", mine)
    elif stored != mine:
        diff = sorted(k for k in {**stored, **mine} if stored.get(k) != mine.get(k))
        raise ConfigError("storage", f"study {spec.name!r} in {storage} was run with other "
                                     f"settings ({', '.join(diff)}); use another storage "
                                     "or the same settings")
    return study


@dataclass(frozen=True)
class TuneResult:
    """A finished study: the best parameters and their preset.

    Attributes:
        spec: the study's settings.
        best_value: the best trial's objective.
        best_params: the best trial's parameters.
        best_trial: the best trial's number.
        trials: completed trials (== spec.trials).
        preset: the tuned preset (``tuned-<plant>-<method>``).
        provenance: how it was found (written into the preset file).

    """

    spec: TuneSpec
    best_value: float
    best_params: dict[str, Any]
    best_trial: int
    trials: int
    preset: Preset
    provenance: dict[str, Any]


def _complete(study: Any) -> list[Any]:
    state = _optuna().trial.TrialState.COMPLETE
    return [t for t in study.trials if t.state == state]


def tune(spec: TuneSpec, storage: str | None = None, n_jobs: int | None = 1,
         log: Callable[[str], None] | None = None) -> TuneResult:
    """Run (or resume) the study of ``spec`` up to ``spec.trials`` completed trials.

    Args:
        spec: the study.
        storage: optuna storage (:func:`make_storage`; ``None``: in memory).
        n_jobs: worker processes of each trial's episodes.
        log: called with one line per finished trial.

    Raises:
        ConfigError: a stored study of the same name with other settings.
        MissingDependency: optuna is not installed.

    """
    optuna = _optuna()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = _study(spec, storage)
    params = space(spec.method, spec.plant)

    def run(trial: Any) -> float:
        values = {p.name: p.suggest(trial) for p in params}
        value, records = run_trial(spec, values, n_jobs)
        trial.set_user_attr("success", sum(bool(r["success"]) for r in records))
        trial.set_user_attr("collided", sum(bool(r["collided"]) for r in records))
        if log is not None:
            log(f"{spec.name} trial {trial.number}: {value:.3f} "
                f"({trial.user_attrs['success']}/{len(records)} successes)")
        return value

    commit = _commit()  # the code the trials run (taken before the first one)
    if not study.trials:  # trial 0: the method's untuned preset, the same start for all
        study.enqueue_trial(start_values(get_preset(default_preset_name(spec.plant)),
                                         spec.method, spec.plant))
    remaining = spec.trials - len(_complete(study))
    if remaining > 0:
        study.optimize(run, n_trials=remaining)
    best = max(_complete(study), key=lambda t: (t.value, -t.number))
    return _result(spec, study, best, storage, commit)


@functools.cache
def _commit() -> str:
    """HEAD when this process's first study started, cached for the process.

    Every later study of the process runs that code too: a commit made during a long run
    must not be recorded as the code of its later studies.
    """
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"],
                             capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def _result(spec: TuneSpec, study: Any, best: Any, storage: str | None,
            commit: str) -> TuneResult:
    base = get_preset(default_preset_name(spec.plant))
    name = tuned_preset_name(spec.plant, spec.method)
    date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    prov: dict[str, Any] = {
        **{k: v for k, v in spec.settings().items() if k not in ("worlds", "space")},
        "train_worlds": spec.settings()["worlds"], "budget_episodes": spec.budget,
        "safety_margin_range": spec.settings()["space"]["safety_margin"],
        "sampler": "optuna TPESampler", "optuna": _optuna().__version__,
        "storage": storage or "memory", "objective": OBJECTIVE,
        "best_value": float(best.value), "best_trial": int(best.number),
        "best_successes": int(best.user_attrs.get("success", -1)),
        "date": date, "commit": commit,
    }
    prov = {k: v for k, v in prov.items() if v is not None}
    desc = (f"{spec.method} on the {spec.plant} tuned by mobo tune: TPE seed {spec.seed}, "
            f"{spec.trials} trials x {spec.episodes} training episodes = {spec.budget}, best "
            f"value {best.value:.3f}, {date[:10]}, commit {commit[:10]}")
    preset = dataclasses.replace(candidate(base, spec.method, best.params, name, desc),
                                 notes={**base.notes, **_notes(spec, best)})
    return TuneResult(spec, float(best.value), dict(best.params), int(best.number),
                      len(_complete(study)), preset, prov)


def _flat(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping) and v:
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _notes(spec: TuneSpec, best: Any) -> dict[str, str]:
    """A note for every setting the study changed from the base preset."""
    base = get_preset(default_preset_name(spec.plant))
    old = _flat(base.values())
    why = (f"tuned by mobo tune (study {spec.name}, best of {spec.trials} trials x "
           f"{spec.episodes} episodes: trial {best.number}; docs/tuning.md)")
    changed = _flat(overrides(base, spec.method, best.params))
    return {k: why for k, v in changed.items() if old.get(k) != v}


# ----------------------------------------------------------------------------- files
def preset_file_data(result: TuneResult) -> dict[str, Any]:
    """The preset-file table of a tuned preset (:mod:`mobo.sim.preset_files`)."""
    spec = result.spec
    base = default_preset_name(spec.plant)
    o = overrides(get_preset(base), spec.method, result.best_params)
    return {"name": result.preset.name, "description": result.preset.description,
            "base": base, **o, "notes": _notes_for_file(result), "provenance": result.provenance}


def _notes_for_file(result: TuneResult) -> dict[str, str]:
    base = get_preset(default_preset_name(result.spec.plant))
    return {k: v for k, v in result.preset.notes.items() if base.notes.get(k) != v}


def write_preset(result: TuneResult, out_dir: str | Path) -> Path:
    """Write the tuned preset file ``<out_dir>/<name>.toml`` atomically; returns its path."""
    from mobo.lab.files import atomic_write_text
    from mobo.sim.preset_files import preset_toml

    path = Path(out_dir) / f"{result.preset.name}.toml"
    header = (f"Written by mobo tune ({result.provenance['date']}): do not edit by hand;\n"
              "re-run the study instead (docs/tuning.md).")
    atomic_write_text(path, preset_toml(preset_file_data(result), header))
    return path


def tuned_jobs(jobs: Sequence[Job]) -> list[Job]:
    """``mobo compare --preset tuned``: each job with its method's tuned preset.

    Raises:
        ConfigError: a method without a tuned preset for its plant (names ``mobo tune``).

    """
    from mobo.sim.presets import PRESETS
    from mobo.sim.scenario import load_scenario

    out = []
    for j in jobs:
        plant = j.plant or load_scenario(j.scenario).plant
        name = tuned_preset_name(plant, j.method)
        if name not in PRESETS:
            raise ConfigError("preset", f"no tuned preset {name!r}: run mobo tune --method "
                                        f"{j.method} --plant {plant} --write (docs/tuning.md)")
        out.append(dataclasses.replace(j, options={**j.options, "preset": name}))
    return out
