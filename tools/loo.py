"""Leave-one-map-out evaluation of segmap on the shared benchmark half.

segmap's defaults were chosen by sweeps on the same ten maps that make eval
scores, so make eval's figures are in-sample. This module measures what the
choosing costs on a map it was not made on:

1. Every parameter listed in tools/swept.yaml takes each value of its grid in
   turn, the others at the preset's values (one at a time), and every value is
   scored on every map, plain and furnished (:meth:`Sweep.settings`).
2. For each map in turn, the *held-out* map, each parameter's value is chosen
   on the other maps by :func:`objective`: the mean over those maps, plain and
   furnished, of (Bormann R + Bormann P + MAORIS MCC) / 3. A value must
   beat the preset's by more than :data:`TIE` to replace it (:func:`choose`).
3. The choices are combined as a sweep by hand would: starting from the
   preset, each parameter's choice is added in the order of its gain, and
   kept only if the combination still raises the objective on the other
   maps (:func:`combine`); choices that each help alone can hurt together.
4. The held-out map is segmented with the combination, plain, furnished,
   with bins and with salt noise, and scored.

The out-of-sample figure of a metric is then its mean (or median) over the
held-out maps. The held-out map takes no part in any choice. Choosing one
parameter at a time ignores what a value of one parameter would be worth
with another's changed; it costs one run per value and map (and a few per
fold for the combination) instead of one per point of the joint grid.

The segmentation runs in-process (``segmap.api.segment`` on grids loaded once
per worker with ``load_map(path, resolution=0.05, free_above=250)``) on
worker processes of one numba thread each, and is scored by
segmap.evaluation. Nothing is kept between runs: every figure comes from the
code as it is.
"""

import importlib
import math
import signal
import statistics
import sys
import threading
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from segmap import evaluation as ev  # noqa: E402
from segmap.errors import SegmapError  # noqa: E402
from segmap.params import Params, from_mapping, resolve_params  # noqa: E402

BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark"
CONFIG = ROOT / "configs" / "default.yaml"
SWEPT = ROOT / "tools" / "swept.yaml"

#: map variants: folder of the benchmark they are read from (noise: the plain maps, salted)
FOLDERS = {"plain": "maps", "furnished": "maps_furnished", "bins": "maps_trashbins", "noise": "maps"}
KINDS = tuple(FOLDERS)
OBJECTIVE_KINDS = ("plain", "furnished")
OBJECTIVE_KEYS = ("bormann_recall", "bormann_precision", "maoris_mcc")
SALT_SHARE = 0.005
"""Share of a map's free cells that salt noise turns occupied."""
SALT_SEED = 14
TIE = 1e-4
"""A value replaces the preset's only when it raises the objective by more than this (0.01 points)."""
PLATEAU_POINTS = 0.3
"""A parameter has a plateau when -30 % and +30 % move R and P by less than this (points)."""
# Issue 14's targets, checked on the out-of-sample figures (the last two are upper bounds)
TARGETS = {"plain R": 97.0, "plain P": 97.0, "plain MCC mean": 0.90, "plain MCC median": 0.95,
           "furnished R": 95.5, "furnished P": 97.0, "bins within (points)": 0.5,
           "noise label change, largest (%)": 3.0}
KEPT_KEYS = ev.METRIC_KEYS + ("seconds", "cpu_seconds", "label_change")


class LooError(Exception):
    """A reason to stop, printed as one message."""


# --------------------------------------------------------------------------- values


def same_value(a, b):
    """Whether two parameter values are the same setting (1.0 and 1 are; True and 1 are not)."""
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
        return a is b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def show(value):
    """A parameter value as the YAML presets write it."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _round(value, digits=4):
    if value == 0:
        return 0.0
    return round(value, digits - 1 - int(math.floor(math.log10(abs(value)))))


@dataclass(frozen=True)
class Sweep:
    """The swept parameters, their grids and the preset they vary.

    Attributes
    ----------
    base : dict
        The preset's parameters (``Params.to_dict()``), the others' values while one varies.
    grids : dict
        Parameter name -> tuple of values, the preset's value among them.
    plateau : dict
        Parameter name -> (values below, values above) the preset's that the
        plateau test compares: -30 % and +30 % for factor grids.
    fixed : tuple of str
        Parameters declared not swept.
    unlisted : tuple of str
        Parameters of segmap that the list names neither swept nor fixed.
    dropped : tuple of str
        Grid values the parameter refuses, as ``name=value``.
    """

    base: dict
    grids: dict
    plateau: dict
    fixed: tuple = ()
    unlisted: tuple = ()
    dropped: tuple = ()

    def settings(self, plateau_only=False):
        """``(name, value)`` of every grid value that is not the preset's."""
        out = []
        for name, values in self.grids.items():
            chosen = values
            if plateau_only:
                low, high = self.plateau[name]
                chosen = low + high
            out += [(name, value) for value in chosen if not same_value(value, self.base[name])]
        return out

    def only(self, names):
        unknown = [name for name in names if name not in self.grids]
        if unknown:
            raise LooError(f"not swept parameters: {', '.join(unknown)} "
                           f"(swept: {', '.join(self.grids)})")
        return Sweep(base=self.base, grids={n: self.grids[n] for n in names},
                     plateau={n: self.plateau[n] for n in names}, fixed=self.fixed,
                     unlisted=self.unlisted, dropped=self.dropped)

    def with_values(self, name, values):
        """The same sweep with ``name`` taking ``values`` (the preset's added)."""
        grids, plateau = dict(self.grids), dict(self.plateau)
        values = _with_default(values, self.base[name])
        grids[name] = tuple(values)
        plateau[name] = _neighbours(values, self.base[name])
        return Sweep(base=self.base, grids=grids, plateau=plateau, fixed=self.fixed,
                     unlisted=self.unlisted, dropped=self.dropped)


def _with_default(values, default):
    out = []
    for value in list(values) + [default]:
        if not any(same_value(value, seen) for seen in out):
            out.append(value)
    numbers = [v for v in out if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if len(numbers) == len(out):
        out.sort()
    return out


def _neighbours(values, default):
    """The values next to the preset's in a numeric grid, else every other value."""
    numbers = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if isinstance(default, (int, float)) and not isinstance(default, bool) and numbers:
        below = [v for v in numbers if v < default and not same_value(v, default)]
        above = [v for v in numbers if v > default and not same_value(v, default)]
        return (tuple(below[-1:]), tuple(above[:1]))
    return ((), tuple(v for v in values if not same_value(v, default)))


#: The value each constant had before any run changed it: module.ATTRIBUTE -> value.
_ORIGINAL = {}


def configure(values):
    """The :class:`~segmap.params.Params` of ``values``, after setting the constants among them.

    A name with a dot is a constant of a segmap module (``fusion.SURE_FUSION``
    is ``segmap.fusion.SURE_FUSION``): the shapes the stages look for, fixed
    where they are defined, but chosen on the benchmark like the parameters,
    so they are swept too. Every constant an earlier call changed is first put
    back, so a worker process runs each setting as if it were its first.
    """
    for name, value in _ORIGINAL.items():
        module, attribute = name.rsplit(".", 1)
        setattr(importlib.import_module(f"segmap.{module}"), attribute, value)
    for name, value in values.items():
        if "." in name:
            module, attribute = name.rsplit(".", 1)
            _ORIGINAL.setdefault(name, constant_value(name))
            setattr(importlib.import_module(f"segmap.{module}"), attribute, value)
    return from_mapping({name: value for name, value in values.items() if "." not in name})


def constant_value(name):
    """The value the segmap constant ``name`` (``module.ATTRIBUTE``) is defined with."""
    if name in _ORIGINAL:
        return _ORIGINAL[name]
    module, attribute = name.rsplit(".", 1)
    try:
        return getattr(importlib.import_module(f"segmap.{module}"), attribute)
    except (ImportError, AttributeError):
        raise LooError(f"segmap has no constant {name}; update the list") from None


def read_sweep(path=SWEPT, config=CONFIG):
    """Read the list of swept parameters and build their grids around ``config``'s values.

    Raises
    ------
    LooError
        If the file is unreadable, names a parameter segmap does not have, or
        a grid cannot be built.
    """
    try:
        base = resolve_params(config).to_dict()
    except SegmapError as error:
        raise LooError(str(error)) from None
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as error:
        raise LooError(f"{path}: cannot read the list of swept parameters ({error})") from None
    swept, fixed = data.get("swept") or {}, data.get("fixed") or {}
    constants = data.get("constants") or {}
    factors = [float(f) for f in data.get("factors", (0.7, 0.85, 1.0, 1.15, 1.3))]
    if not all(isinstance(part, dict) for part in (swept, fixed, constants)):
        raise LooError(f"{path}: `swept`, `fixed` and `constants` must be mappings of names")
    for name in constants:
        base[name] = constant_value(name)
    swept = {**swept, **constants}
    unknown = sorted((set(swept) | set(fixed)) - set(base))
    if unknown:
        raise LooError(f"{path} names parameters segmap does not have: {', '.join(unknown)}; "
                       "update the list")
    both = sorted(set(swept) & set(fixed))
    if both:
        raise LooError(f"{path}: both swept and fixed: {', '.join(both)}")
    grids, plateau, dropped = {}, {}, []
    for name, spec in swept.items():
        spec = spec or {}
        default = base[name]
        if "values" in spec:
            values = list(spec["values"])
        elif isinstance(default, (int, float)) and not isinstance(default, bool):
            values = [_round(default * f) for f in factors]
            if isinstance(default, int):
                values = [int(round(v)) for v in values]
            if "max" in spec:
                values = [min(v, spec["max"]) for v in values]
            if "min" in spec:
                values = [max(v, spec["min"]) for v in values]
        else:
            raise LooError(f"{path}: {name} is {show(default)} in {Path(config).name}, "
                           "so it needs its `values`")
        if spec.get("none"):
            values.append(None)
        valid = []
        for value in values:
            try:
                if "." not in name:
                    from_mapping({**{k: v for k, v in base.items() if "." not in k}, name: value})
                valid.append(value)
            except SegmapError:
                dropped.append(f"{name}={show(value)}")
        values = _with_default(valid, default)
        grids[name] = tuple(values)
        if "values" in spec:
            plateau[name] = _neighbours(values, default)
        else:
            ends = [v for v in values if v is not None]
            plateau[name] = (tuple(v for v in ends[:1] if not same_value(v, default)),
                             tuple(v for v in ends[-1:] if not same_value(v, default)))
    unlisted = tuple(name for name in base if name not in swept and name not in fixed)
    base = dict(base)
    return Sweep(base=base, grids=grids, plateau=plateau, fixed=tuple(fixed),
                 unlisted=unlisted, dropped=tuple(dropped))


def changes_of(values, base):
    """The ``(name, value)`` pairs of ``values`` that differ from ``base``, sorted: a run's key."""
    return tuple(sorted((name, value) for name, value in values.items()
                        if not same_value(value, base[name])))


# --------------------------------------------------------------------------- one run


def salted(grid, stem, share=SALT_SHARE, seed=SALT_SEED):
    """The grid with ``share`` of its free cells turned occupied, at random but seeded per map."""
    from dataclasses import replace

    from segmap.grid import FREE, OCCUPIED

    free = np.flatnonzero(grid.cells == FREE)
    rng = np.random.default_rng([seed, zlib.crc32(stem.encode())])
    chosen = rng.choice(free, size=int(round(share * free.size)), replace=False)
    cells = grid.cells.copy()
    cells.flat[chosen] = OCCUPIED
    return replace(grid, cells=cells)


_WORKER = {}


def _start_worker(base, benchmark):
    import numba

    numba.set_num_threads(1)  # two workers on two cores
    _WORKER.update(base=base, benchmark=Path(benchmark), grids={}, truths={})
    _warm_up(base)


def _warm_up(base):
    """Segment a small map once, so loading the compiled kernels is not timed on a benchmark map."""
    from segmap.api import segment
    from segmap.grid import FREE, OCCUPIED, OccupancyGrid

    cells = np.full((80, 160), OCCUPIED, dtype=np.uint8)
    cells[2:-2, 2:78] = FREE
    cells[2:-2, 82:-2] = FREE
    cells[30:50, 78:82] = FREE         # a door between two rooms
    cells[20:24, 120:124] = OCCUPIED   # a table
    segment(OccupancyGrid(cells=cells, resolution=0.05), configure(base))


def _grid(kind, stem):
    from segmap.io import load_map

    key = (kind, stem)
    if key not in _WORKER["grids"]:
        path = _WORKER["benchmark"] / FOLDERS[kind] / f"{stem}.png"
        grid = load_map(path, resolution=0.05, free_above=250)
        _WORKER["grids"][key] = salted(grid, stem) if kind == "noise" else grid
    return _WORKER["grids"][key]


def _truth(stem):
    if stem not in _WORKER["truths"]:
        _WORKER["truths"][stem] = ev.read_ground_truth(_WORKER["benchmark"] / "ground_truth"
                                                       / f"{stem}.png")
    return _WORKER["truths"][stem]


def run_case(changes, stem, kinds):
    """Segment one map with the preset changed by ``changes``, in each of ``kinds``, and score it.

    Returns
    -------
    dict
        kind -> :func:`segmap.evaluation.evaluate_pair`'s scores plus ``seconds``
        (wall time of ``segment``) and ``cpu_seconds`` (processor time of
        ``segment`` and the scoring); ``noise`` also has ``label_change``
        against ``plain``.
    """
    from segmap.api import segment

    params = configure({**_WORKER["base"], **dict(changes)})
    labels, out = {}, {}
    order = sorted(kinds, key=lambda kind: kind == "noise")  # noise compares with plain
    for kind in order:
        if kind == "noise" and "plain" not in labels:
            labels["plain"] = segment(_grid("plain", stem), params).labels
        start, cpu = time.perf_counter(), time.process_time()
        result = segment(_grid(kind, stem), params)
        seconds = time.perf_counter() - start
        labels[kind] = result.labels
        scores = ev.evaluate_pair(result.labels, _truth(stem))
        scores["seconds"] = seconds
        scores["cpu_seconds"] = time.process_time() - cpu  # segment and scoring, one thread
        if kind == "noise":
            scores["label_change"] = ev.label_change(labels["plain"], result.labels)
        out[kind] = {key: scores[key] for key in KEPT_KEYS if key in scores}
    return out


def _run_case(task):
    changes, stem, kinds = task
    try:
        return (changes, stem), run_case(changes, stem, kinds)
    except SegmapError as error:  # name the run; a crash keeps its traceback
        raise LooError(f"{stem} with {_changes_text(changes) or 'the preset'}: {error}") from None


def _pixels(stem):
    from PIL import Image

    with Image.open(BENCHMARK / "maps" / f"{stem}.png") as image:  # reads the header only
        return image.size[0] * image.size[1]


def _exit_on_terminate(signum, frame):
    raise SystemExit(128 + signum)


class Runner:
    """Runs :func:`run_case` on worker processes; results by ``(changes, stem)``.

    A case asked for again returns what this runner already has (within one
    run only; nothing is kept on disk).
    """

    def __init__(self, base, jobs=2, log=None):
        self.base, self.jobs, self.log = base, max(1, int(jobs)), log
        self.results = {}
        self.cases = 0
        self._pool = None

    def __enter__(self):
        # A terminated run (`kill`, a CI timeout) must end its workers too: by default SIGTERM
        # ends this process at once, and the spawned workers live on without it.
        self._previous = None
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, _exit_on_terminate)
        self._pool = ProcessPoolExecutor(self.jobs, mp_context=get_context("spawn"),
                                         initializer=_start_worker,
                                         initargs=(self.base, str(BENCHMARK)))
        return self

    def __exit__(self, *exc):
        try:
            self._pool.shutdown(cancel_futures=True)
        finally:
            if self._previous is not None:
                signal.signal(signal.SIGTERM, self._previous)

    def run(self, tasks, what="runs"):
        """Run ``{(changes, stem): kinds}`` that are not done yet; return nothing."""
        todo = []
        for (changes, stem), kinds in tasks.items():
            have = self.results.get((changes, stem), {})
            missing = tuple(kind for kind in KINDS if kind in kinds and kind not in have)
            if missing:
                todo.append((changes, stem, missing))
        if not todo:
            return
        sizes = {stem: _pixels(stem) for _, stem, _ in todo}
        todo.sort(key=lambda task: -sizes[task[1]] * len(task[2]))  # big maps first: even load
        start, done, step = time.perf_counter(), 0, max(1, len(todo) // 10)
        futures = [self._pool.submit(_run_case, task) for task in todo]
        try:
            for future in as_completed(futures):
                key, scores = future.result()
                self.results.setdefault(key, {}).update(scores)
                done += 1
                self.cases += 1
                if self.log and (done % step == 0 or done == len(todo)):
                    self.log(f"  {what}: {done}/{len(todo)} maps done, "
                             f"{time.perf_counter() - start:.0f} s")
        except LooError as error:
            raise LooError(f"segment failed on {error}") from None

    def cpu_seconds(self):
        """Processor seconds the workers spent on every run: the time on idle cores."""
        return sum(float(row.get("cpu_seconds", 0.0)) for kinds in self.results.values()
                   for row in kinds.values())

    def rows(self, changes, stems, kind):
        return [self.results[(changes, stem)][kind] for stem in stems]


# --------------------------------------------------------------------------- the protocol


def objective(rows_by_kind):
    """Mean over maps and kinds of (Bormann R + Bormann P + MAORIS MCC) / 3; NaN counts 0."""
    values = [np.nan_to_num(float(row[key]), nan=0.0)
              for rows in rows_by_kind for row in rows for key in OBJECTIVE_KEYS]
    return float(np.mean(values)) if values else float("nan")


def setting_objective(runner, base, name, value, stems):
    """:func:`objective` on ``stems`` of the preset with ``name`` set to ``value`` (None: the preset)."""
    changes = () if name is None else changes_of({name: value}, base)
    return objective([runner.rows(changes, stems, kind) for kind in OBJECTIVE_KINDS])


def choose(sweep, runner, stems):
    """Each swept parameter's value with the best :func:`objective` on ``stems``.

    The preset's value stays unless another beats it by more than
    :data:`TIE`; among the others, the earlier value of the grid wins a tie.
    """
    picks = {}
    for name, values in sweep.grids.items():
        default = sweep.base[name]
        scores = [setting_objective(runner, sweep.base, name, value, stems) for value in values]
        best = int(np.argmax(scores))
        at_preset = [i for i, value in enumerate(values) if same_value(value, default)]
        if at_preset and scores[at_preset[0]] >= scores[best] - TIE:
            best = at_preset[0]
        picks[name] = values[best]
    return picks


def combine(sweep, runner, trains, singles):
    """Add each fold's one-at-a-time choices to the preset one by one, keeping those that help together.

    For every fold (a list of training maps), the parameters whose own choice
    beats the preset's are tried in the order of that gain: each is added to
    the fold's current combination, the combination is run on the fold's
    maps, and it is kept only if the :func:`objective` there rises by more
    than :data:`TIE`. Choices that each help alone can hurt together (two
    changes that each merge one more pair of rooms, say); this is how a
    sweep by hand would stop short of them. All folds advance in step, so
    each round's runs go to the workers together.

    Parameters
    ----------
    sweep : Sweep
    runner : Runner
        Holds the sweep's runs; the combinations' runs are added.
    trains : dict
        Fold key -> list of training maps.
    singles : dict
        Fold key -> {parameter: one-at-a-time choice} (:func:`choose`).

    Returns
    -------
    dict
        Fold key -> {parameter: value} for every swept parameter.
    """
    base = sweep.base
    state = {}
    for fold, train in trains.items():
        preset = setting_objective(runner, base, None, None, train)
        gains = []
        for index, (name, value) in enumerate(singles[fold].items()):
            if not same_value(value, base[name]):
                gains.append((setting_objective(runner, base, name, value, train) - preset,
                              -index, name, value))
        queue = [(name, value) for *_, name, value in sorted(gains, reverse=True)]
        state[fold] = {"current": {}, "score": preset, "queue": queue}
    round_ = 0
    while any(st["queue"] for st in state.values()):
        round_ += 1
        trials = {}
        for fold, st in state.items():
            if st["queue"]:
                name, value = st["queue"].pop(0)
                trials[fold] = {**st["current"], name: value}
        runner.run({(changes_of(trial, base), stem): OBJECTIVE_KINDS
                    for fold, trial in trials.items() for stem in trains[fold]},
                   f"combinations, round {round_}")
        for fold, trial in trials.items():
            changes = changes_of(trial, base)
            score = objective([runner.rows(changes, trains[fold], kind) for kind in OBJECTIVE_KINDS])
            if score > state[fold]["score"] + TIE:
                state[fold].update(current=trial, score=score)
    return {fold: {**{name: base[name] for name in sweep.grids}, **st["current"]}
            for fold, st in state.items()}


ALL = None
"""The fold key of choosing on all maps (the in-sample sweep)."""


@dataclass
class Study:
    """A sweep on the benchmark with its leave-one-map-out choices.

    Attributes
    ----------
    sweep : Sweep
    stems : list of str
    runner : Runner
        Every run's scores, by ``(changes, stem)``.
    single : dict
        Held-out map (or :data:`ALL`) -> {parameter: value chosen alone on the other maps}.
    chosen : dict
        Held-out map (or :data:`ALL`) -> {parameter: value} after :func:`combine`:
        the choice the held-out map is scored with.
    seconds : float
        Wall time of the whole study.
    """

    sweep: Sweep
    stems: list
    runner: Runner
    single: dict = field(default_factory=dict)
    chosen: dict = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def base(self):
        return self.sweep.base

    @property
    def has_folds(self):
        return bool(self.chosen)

    def fold_changes(self, stem):
        return changes_of(self.chosen[stem], self.base)

    def in_sample(self, kind):
        return self.runner.rows((), self.stems, kind)

    def out_of_sample(self, kind):
        return [self.runner.results[(self.fold_changes(stem), stem)][kind] for stem in self.stems]

    def uncombined_out_of_sample(self, kind):
        """Held-out rows with all one-at-a-time choices applied together, unchecked."""
        return [self.runner.results[(changes_of(self.single[stem], self.base), stem)][kind]
                for stem in self.stems]

    def all_maps_rows(self, kind):
        return self.runner.rows(changes_of(self.chosen[ALL], self.base), self.stems, kind)

    def value_rows(self, name, value, kind):
        return self.runner.rows(changes_of({name: value}, self.base), self.stems, kind)

    def single_out_of_sample(self, name, kind):
        """Held-out rows when only ``name`` is chosen on the other maps (others at the preset)."""
        return [self.runner.results[(changes_of({name: self.single[stem][name]}, self.base),
                                     stem)][kind] for stem in self.stems]


def run_study(sweep, stems, jobs=2, log=print, robustness=True, plateau_only=False, folds=True):
    """Sweep, choose on each fold, and score the held-out maps (module docstring).

    Parameters
    ----------
    sweep : Sweep
    stems : list of str
        Benchmark maps; leave-one-map-out needs at least two.
    jobs : int
        Worker processes.
    log : callable or None
        Progress lines.
    robustness : bool
        Also run the bins and salt-noise variants, with the preset and with
        each fold's choice.
    plateau_only : bool
        Sweep only the values the plateau test needs, and choose nothing.
    folds : bool
        Choose and score held-out maps (needs the full grids).
    """
    start = time.perf_counter()
    if folds and len(stems) < 2:
        raise LooError("leave-one-map-out needs at least two maps")
    extra = ("bins", "noise") if robustness else ()
    with Runner(sweep.base, jobs, log) as runner:
        study = Study(sweep=sweep, stems=list(stems), runner=runner)
        tasks = {((), stem): OBJECTIVE_KINDS + extra for stem in stems}
        for name, value in sweep.settings(plateau_only):
            for stem in stems:
                tasks[(changes_of({name: value}, sweep.base), stem)] = OBJECTIVE_KINDS
        if log:
            log(f"sweep: {len(tasks) // len(stems)} settings x {len(stems)} maps, "
                f"{jobs} workers")
        runner.run(tasks, "sweep")
        if folds and not plateau_only:
            trains = {stem: [s for s in stems if s != stem] for stem in stems}
            trains[ALL] = list(stems)
            study.single = {fold: choose(sweep, runner, train) for fold, train in trains.items()}
            study.chosen = combine(sweep, runner, trains, study.single)
            tasks = {}
            for stem in stems:
                tasks[(changes_of(study.single[stem], sweep.base), stem)] = OBJECTIVE_KINDS
            for stem in stems:
                key = (study.fold_changes(stem), stem)
                tasks[key] = tuple(dict.fromkeys(tasks.get(key, ()) + OBJECTIVE_KINDS + extra))
            runner.run(tasks, "held-out maps")
    study.seconds = time.perf_counter() - start
    return study


# --------------------------------------------------------------------------- figures


def figures(rows):
    """Mean R, P (percent), MCC mean and median, F1 mean of per-map scores."""
    def mean(key):
        values = [float(row[key]) for row in rows if row.get(key) is not None
                  and np.isfinite(row[key])]
        return statistics.fmean(values) if values else float("nan")

    mccs = [float(row["maoris_mcc"]) for row in rows if np.isfinite(row["maoris_mcc"])]
    return {"R": 100 * mean("bormann_recall"), "P": 100 * mean("bormann_precision"),
            "MCC mean": mean("maoris_mcc"),
            "MCC median": statistics.median(mccs) if mccs else float("nan"),
            "F1": mean("f1"), "seconds": statistics.median(float(r["seconds"]) for r in rows)}


def _rp(fig):
    return f"{fig['R']:.1f} / {fig['P']:.1f}"


def _mcc(fig):
    return f"{fig['MCC mean']:.2f} / {fig['MCC median']:.2f}"


def _row(cells):
    return "| " + " | ".join(str(cell) for cell in cells) + " |"


def _table(header, rows):
    return [_row(header), "|" + "---|" * len(header), *(_row(r) for r in rows)]


def headline_table(study):
    """In-sample (the preset), out-of-sample (leave one map out) and an in-sample sweep's pick."""
    header = ["figures", "plain R / P", "plain MCC mean / median", "plain F1", "furnished R / P",
              "furnished MCC mean / median", "furnished F1"]
    lines = []
    for name, rows_of in (("in-sample: the preset on all maps", study.in_sample),
                          ("**out-of-sample**: each map with the values chosen on the others",
                           study.out_of_sample),
                          ("out-of-sample, each parameter's own choice applied together unchecked",
                           study.uncombined_out_of_sample),
                          ("in-sample: the values chosen on all maps", study.all_maps_rows)):
        plain, furnished = figures(rows_of("plain")), figures(rows_of("furnished"))
        lines.append([name, _rp(plain), _mcc(plain), f"{plain['F1']:.2f}", _rp(furnished),
                      _mcc(furnished), f"{furnished['F1']:.2f}"])
    return _table(header, lines)


def folds_table(study):
    """Per held-out map: in-sample and out-of-sample scores, and what the fold changed."""
    header = ["held-out map", "plain R / P / MCC in", "out", "furnished R / P / MCC in", "out",
              "values chosen on the other maps (where not the preset's)"]
    lines = []
    for stem in study.stems:
        cells = [stem]
        for kind in OBJECTIVE_KINDS:
            for changes in ((), study.fold_changes(stem)):
                row = study.runner.results[(changes, stem)][kind]
                cells.append(f"{100 * row['bormann_recall']:.1f} / {100 * row['bormann_precision']:.1f}"
                             f" / {row['maoris_mcc']:.2f}")
        changes = study.fold_changes(stem)
        cells.append(", ".join(f"{n}={show(v)}" for n, v in changes) or "the preset")
        lines.append(cells)
    return _table(header, lines)


def picks_table(study):
    """Per swept parameter that any fold moves: the preset's value and each fold's choice.

    A value in brackets was chosen alone but not kept in the combination.
    """
    folds = list(study.stems) + [ALL]
    moved = [name for name in study.sweep.grids
             if any(not same_value(study.single[f][name], study.base[name]) for f in folds)]
    header = ["parameter", "preset", *study.stems, "all maps"]
    lines = []
    for name in moved:
        cells = [name, show(study.base[name])]
        for fold in folds:
            kept, alone = study.chosen[fold][name], study.single[fold][name]
            if not same_value(kept, study.base[name]):
                cells.append(show(kept))
            elif not same_value(alone, study.base[name]):
                cells.append(f"({show(alone)})")
            else:
                cells.append("·")
        lines.append(cells)
    kept = [name for name in study.sweep.grids if name not in moved]
    return _table(header, lines), kept


def sweep_table(study, names=None):
    """In-sample figures of every value, and the out-of-sample figure of choosing among them."""
    header = ["parameter", "value", "plain R / P", "plain MCC mean / median", "furnished R / P",
              "furnished MCC mean / median", "objective", "s per map"]
    lines = []
    for name in names or study.sweep.grids:
        for value in study.sweep.grids[name]:
            plain = figures(study.value_rows(name, value, "plain"))
            furnished = figures(study.value_rows(name, value, "furnished"))
            score = setting_objective(study.runner, study.base, name, value, study.stems)
            mark = " (preset)" if same_value(value, study.base[name]) else ""
            lines.append([name, show(value) + mark, _rp(plain), _mcc(plain), _rp(furnished),
                          _mcc(furnished), f"{score:.4f}", f"{plain['seconds']:.2f}"])
        if study.has_folds:
            rows = {kind: study.single_out_of_sample(name, kind) for kind in OBJECTIVE_KINDS}
            plain, furnished = figures(rows["plain"]), figures(rows["furnished"])
            chosen = [show(study.single[stem][name]) for stem in study.stems]
            counts = ", ".join(f"{value} x{chosen.count(value)}" for value in dict.fromkeys(chosen))
            lines.append([name, f"**leave-one-map-out choice** ({counts})", _rp(plain), _mcc(plain),
                          _rp(furnished), _mcc(furnished),
                          f"{objective([rows[k] for k in OBJECTIVE_KINDS]):.4f}", ""])
    return _table(header, lines)


def plateau_rows(study):
    """Per swept parameter: values below / at / above the preset, R and P there, and the widest move."""
    out = []
    for name, (low, high) in study.sweep.plateau.items():
        values = list(low) + [study.base[name]] + list(high)
        cells = {}
        for kind in OBJECTIVE_KINDS:
            figs = [figures(study.value_rows(name, value, kind)) for value in values]
            for key in ("R", "P"):
                cells[(kind, key)] = [fig[key] for fig in figs]
        at = len(low)
        moves = [abs(v - series[at]) for series in cells.values() for v in series]
        default = study.base[name]
        numeric = isinstance(default, (int, float)) and not isinstance(default, bool)
        out.append({"name": name, "values": values, "at": at, "cells": cells,
                    "move": max(moves) if moves else 0.0, "numeric": numeric})
    return out


def steep(study):
    """Numeric swept parameters without a plateau: +-30 % moves R or P by PLATEAU_POINTS or more."""
    return [item["name"] for item in plateau_rows(study)
            if item["numeric"] and item["move"] >= PLATEAU_POINTS]


def plateau_table(study):
    header = ["parameter", "values (-30 % / preset / +30 %)", "plain R", "plain P", "furnished R",
              "furnished P", "largest move (points)", "plateau"]
    lines = []
    for item in plateau_rows(study):
        cells = [item["name"], " / ".join(show(v) for v in item["values"])]
        for kind in OBJECTIVE_KINDS:
            for key in ("R", "P"):
                cells.append(" / ".join(f"{v:.1f}" for v in item["cells"][(kind, key)]))
        verdict = "– (a switch)" if not item["numeric"] else \
            "yes" if item["move"] < PLATEAU_POINTS else "**no**"
        cells += [f"{item['move']:.2f}", verdict]
        lines.append(cells)
    return _table(header, lines)


def robustness(study, rows_of):
    """Bins and noise against plain for one way of choosing the parameters (``rows_of(kind)``)."""
    plain, bins, noise = (figures(rows_of(kind)) for kind in ("plain", "bins", "noise"))
    changes = [100 * float(row["label_change"]) for row in rows_of("noise")]
    return {"plain": plain, "bins": bins, "noise": noise, "changes": changes,
            "bins move": max(abs(bins["R"] - plain["R"]), abs(bins["P"] - plain["P"]))}


def robustness_table(study):
    header = ["parameters", "maps", "R / P", "MCC mean / median", "R, P against plain (points)",
              "labels changed by the noise, mean / largest (%)"]
    lines = []
    for name, rows_of in (("the preset (in-sample)", study.in_sample),
                          ("chosen on the other maps (out-of-sample)", study.out_of_sample)):
        got = robustness(study, rows_of)
        plain = got["plain"]
        lines.append([name, "plain", _rp(plain), _mcc(plain), "", ""])
        for kind in ("bins", "noise"):
            fig = got[kind]
            shift = f"{fig['R'] - plain['R']:+.2f}, {fig['P'] - plain['P']:+.2f}"
            change = (f"{statistics.fmean(got['changes']):.2f} / {max(got['changes']):.2f}"
                      if kind == "noise" else "")
            what = "bins (maps_trashbins)" if kind == "bins" else \
                f"plain + {100 * SALT_SHARE:g} % salt noise"
            lines.append([name, what, _rp(fig), _mcc(fig), shift, change])
    return _table(header, lines)


def targets_table(study):
    """The issue's targets against the out-of-sample figures."""
    plain, furnished = figures(study.out_of_sample("plain")), figures(study.out_of_sample("furnished"))
    got = {"plain R": plain["R"], "plain P": plain["P"], "plain MCC mean": plain["MCC mean"],
           "plain MCC median": plain["MCC median"], "furnished R": furnished["R"],
           "furnished P": furnished["P"]}
    have_robustness = all("bins" in study.runner.results[(study.fold_changes(s), s)]
                          for s in study.stems)
    if have_robustness:
        rob = robustness(study, study.out_of_sample)
        got["bins within (points)"] = rob["bins move"]
        got["noise label change, largest (%)"] = max(rob["changes"])
    lines = []
    for key, target in TARGETS.items():
        if key not in got:
            continue
        upper = key.startswith(("bins", "noise"))
        met = got[key] <= target if upper else got[key] >= target
        fmt = "{:.2f}"
        lines.append([key, ("<= " if upper else ">= ") + fmt.format(target), fmt.format(got[key]),
                      "yes" if met else "**no**"])
    return _table(["out-of-sample figure", "target", "measured", "met"], lines)


def _csv(header, rows):
    import csv
    import io

    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return out.getvalue()


_CSV_KEYS = ("bormann_recall", "bormann_precision", "maoris_mcc", "f1", "mean_iou", "segments",
             "seconds", "cpu_seconds", "label_change")


def _csv_scores(row):
    return ["" if row.get(key) is None else f"{float(row[key]):.6g}" for key in _CSV_KEYS]


def _changes_text(changes):
    return " ".join(f"{name}={show(value)}" for name, value in changes)


def sweep_csv(study):
    """Every run's scores: one line per parameter setting, map and variant."""
    rows = []
    for (changes, stem), kinds in sorted(study.runner.results.items(),
                                         key=lambda item: (len(item[0][0]), str(item[0]))):
        what = "preset" if not changes else "one parameter" if len(changes) == 1 else "several"
        rows += [[what, _changes_text(changes), stem, kind, *_csv_scores(kinds[kind])]
                 for kind in KINDS if kind in kinds]
    return _csv(["run", "changes", "map", "variant", *_CSV_KEYS], rows)


def folds_csv(study):
    """Per held-out map and variant: the scores with the preset and with the fold's choice."""
    rows = []
    for stem in study.stems:
        changes = study.fold_changes(stem)
        for kind in KINDS:
            for what, key in (("in-sample", ()), ("out-of-sample", changes)):
                scores = study.runner.results[(key, stem)]
                if kind in scores:
                    rows.append([stem, kind, what, _changes_text(key), *_csv_scores(scores[kind])])
    return _csv(["held_out", "variant", "figure", "changes", *_CSV_KEYS], rows)


def describe(study, swept_path):
    """What the study did, as Markdown lines."""
    sweep = study.sweep
    n_settings = 1 + len(sweep.settings())
    lines = [
        f"Swept parameters (`{swept_path}`): {len(sweep.grids)}; {n_settings} settings, each "
        f"run on {len(study.stems)} maps plain and furnished, one parameter at a time (the others "
        "at the preset's values). For each held-out map, each parameter takes the value with the "
        "best objective on the other maps: the mean over them, plain and furnished, of "
        f"(R + P + MAORIS MCC) / 3; a value must beat the preset's by more than {TIE:g} to "
        "replace it. These choices are then added to the preset one by one in the order of their "
        "gain, each kept only if the combination raises the objective on the other maps again, "
        "and the held-out map is segmented with the result. The held-out map takes no part in "
        "any choice.",
    ]
    if sweep.fixed:
        lines += ["", "Not swept: " + ", ".join(f"`{name}`" for name in sweep.fixed) + "."]
    if sweep.unlisted:
        lines += ["", "**In neither list of the sweep file** (so not swept, and its value may "
                  "have been tuned in-sample): " + ", ".join(f"`{n}`" for n in sweep.unlisted) + "."]
    if sweep.dropped:
        lines += ["", "Grid values the parameters refuse, left out: " + ", ".join(sweep.dropped) + "."]
    return lines


def log_stderr(text):
    print(text, file=sys.stderr, flush=True)
