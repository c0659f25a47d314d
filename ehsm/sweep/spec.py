"""The ``[sweep]`` section of a scenario file: which keys vary, how they are sampled, which metrics are taken.

A sweep is a list of variants; each variant is a set of overrides of the base scenario (dotted keys as in
``run_scenario(overrides=...)``; an ``[[inputs]]`` entry is addressed by its ``to`` target). Its run id is a
stable hash of those override values, so the same variant always lands in the same folder (resume).
Every problem of the section is reported at once, as a :class:`~ehsm.errors.ScenarioError`.
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ehsm.errors import Problem, ScenarioError
from ehsm.scenario.reader import read_document
from ehsm.sweep.summary import METRIC_KINDS, Metric

METHODS = ("grid", "random", "lhs")
SWEEP_KEYS = ("method", "samples", "seed", "name", "factors", "metrics", "plots", "fork_at")
FACTOR_KEYS = ("key", "input", "field", "name", "values", "range", "num", "scale", "unit")
PLOT_KEYS = ("x", "y", "group", "title", "file")


@dataclass(frozen=True)
class Factor:
    """One varied quantity: either a dotted scenario key or a field of the ``[[inputs]]`` entry driving
    ``input``. ``values`` for explicit values (crossed as a grid); ``range`` (with ``num`` for a grid) otherwise."""

    name: str
    key: str | None
    input: str | None
    field: str
    values: tuple | None
    range: tuple[float, float] | None
    num: int | None
    scale: str
    unit: str

    @property
    def target(self) -> str:
        return self.key if self.key is not None else f"inputs[{self.input}].{self.field}"

    @property
    def sampled(self) -> bool:
        """True when the values come from the random / LHS sampler (a range without ``num``)."""
        return self.values is None and self.num is None

    def grid_values(self) -> list:
        if self.values is not None:
            return list(self.values)
        lo, hi = self.range
        if self.scale == "log":
            return [float(v) for v in np.geomspace(lo, hi, self.num)]
        return [float(v) for v in np.linspace(lo, hi, self.num)]

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map samples in [0, 1) to the range (uniformly, or uniformly in log for ``scale = "log"``)."""
        lo, hi = self.range
        if self.scale == "log":
            return np.exp(np.log(lo) + u * (np.log(hi) - np.log(lo)))
        return lo + u * (hi - lo)


@dataclass(frozen=True)
class Variant:
    """One run of the sweep: the factor values (by factor name) and the overrides they make."""

    index: int
    run_id: str
    values: dict
    targets: dict  # factor target -> value (what the run id hashes)
    overrides: dict


@dataclass(frozen=True)
class SweepPlot:
    x: str
    y: tuple[str, ...]
    group: tuple[str, ...]
    title: str
    file: str


@dataclass
class SweepSpec:
    path: Path
    name: str
    method: str
    samples: int | None
    seed: int | None
    factors: list[Factor]
    metrics: list[Metric]
    plots: list[SweepPlot]
    variants: list[Variant] = field(default_factory=list)
    raw: dict = field(default_factory=dict)
    fork_at: float | None = None
    """Forked sweep: the shared prefix runs once up to this time (s), every variant continues from its checkpoint
    with its changes applied there (docs/checkpoints.md)."""


def run_id(targets: dict) -> str:
    """Stable id of a variant: SHA-256 (first 16 hex digits) of its override targets and values as canonical
    JSON (sorted keys; floats in their shortest round-trip form, so the id does not depend on the process)."""
    text = json.dumps(targets, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _read_factor(k: int, t, inputs: list, problems: list[Problem], file: str, method: str) -> Factor | None:
    where = f"sweep.factors[{k}]"

    def err(key, msg):
        problems.append(Problem(file, f"{where}.{key}" if key else where, msg))

    if not isinstance(t, dict):
        err("", "expected a table with 'key' or 'input' and 'values' or 'range'")
        return None
    n0 = len(problems)
    for key in t:
        if key not in FACTOR_KEYS:
            err(key, f"unknown key; expected one of: {', '.join(sorted(FACTOR_KEYS))}")
    key, inp = t.get("key"), t.get("input")
    if (key is None) == (inp is None):
        err("", "expected exactly one of 'key' (a dotted scenario key such as "
            "\"components.pid.parameters.Kp\") or 'input' (the 'to' of an [[inputs]] entry such as \"valve.i\")")
    if key is not None and (not isinstance(key, str) or not key or any(not p for p in key.split("."))):
        err("key", f"expected a dotted scenario key such as \"components.pid.parameters.Kp\", got {key!r}")
    if key is not None and isinstance(key, str) and key.split(".")[0] in ("sweep", "inputs"):
        err("key", "cannot vary the [sweep] section itself or the [[inputs]] array by key; "
            "use 'input' = \"component.variable\" for an input")
    fld = t.get("field", "value")
    if not isinstance(fld, str) or not fld or fld == "to":
        err("field", f"expected the name of a key of the [[inputs]] entry (e.g. \"value\"), got {fld!r}")
    if "field" in t and key is not None:
        err("field", "'field' applies to 'input' factors only")
    if inp is not None:
        if not isinstance(inp, str):
            err("input", f"expected a string 'component.variable', got {inp!r}")
        elif not any(isinstance(e, dict) and e.get("to") == inp for e in inputs):
            tos = [e.get("to") for e in inputs if isinstance(e, dict)]
            err("input", f"no [[inputs]] entry has to = \"{inp}\" "
                f"(inputs: {', '.join(map(str, tos)) or 'none'})")
    values, rng, num = t.get("values"), t.get("range"), t.get("num")
    scale = t.get("scale", "linear")
    if scale not in ("linear", "log"):
        err("scale", f"expected \"linear\" or \"log\", got {scale!r}")
    if (values is None) == (rng is None):
        err("", "expected exactly one of 'values' (an array) or 'range' ([low, high])")
    if values is not None:
        if not isinstance(values, list) or not values:
            err("values", f"expected a non-empty array, got {values!r}")
        elif any(isinstance(v, dict) for v in values):
            err("values", "expected an array of numbers, strings, booleans or arrays (not tables)")
        elif len({json.dumps(v) for v in values}) != len(values):
            err("values", "values repeat; every variant must be distinct")
        elif any(isinstance(v, float) and not math.isfinite(v) for v in values):
            err("values", "values must be finite")
        if num is not None:
            err("num", "'num' goes with 'range', not with 'values'")
    if rng is not None:
        if not (isinstance(rng, list) and len(rng) == 2 and all(_is_num(v) and math.isfinite(v) for v in rng)):
            err("range", f"expected [low, high] (two finite numbers), got {rng!r}")
            rng = None
        elif not rng[0] < rng[1]:
            err("range", f"expected low < high, got {rng!r}")
        elif scale == "log" and rng[0] <= 0:
            err("range", f"a log scale needs a positive range, got {rng!r}")
        if num is not None and (not isinstance(num, int) or isinstance(num, bool) or num < 2):
            err("num", f"expected an integer >= 2, got {num!r}")
        if num is None and method == "grid":
            err("num", "a grid factor with a 'range' needs 'num' (number of points, ends included)")
    name = t.get("name")
    if name is not None and (not isinstance(name, str) or not name):
        err("name", f"expected a non-empty string, got {name!r}")
    unit = t.get("unit", "")
    if not isinstance(unit, str):
        err("unit", f"expected a string, got {unit!r}")
    if len(problems) > n0:
        return None
    if name is None:
        name = key if key is not None else f"{inp}" + ("" if fld == "value" else f".{fld}")
    return Factor(name, key, inp, fld, tuple(values) if values is not None else None,
                  (float(rng[0]), float(rng[1])) if rng is not None else None, num, scale, unit)


def _read_plot(k: int, t, factors: list[Factor], problems, file) -> SweepPlot | None:
    where = f"sweep.plots[{k}]"
    if not isinstance(t, dict):
        problems.append(Problem(file, where, "expected a table with 'x' and 'y'"))
        return None
    n0 = len(problems)
    for key in t:
        if key not in PLOT_KEYS:
            problems.append(Problem(file, f"{where}.{key}", f"unknown key; expected one of: {', '.join(PLOT_KEYS)}"))
    fnames = [f.name for f in factors]
    x = t.get("x")
    if x not in fnames:
        problems.append(Problem(file, f"{where}.x", f"expected the name of a factor ({', '.join(fnames)}), got {x!r}"))
    y = t.get("y")
    y = [y] if isinstance(y, str) else y
    if not isinstance(y, list) or not y or any(not isinstance(v, str) for v in y):
        problems.append(Problem(file, f"{where}.y", f"expected a metric name or an array of them, got {t.get('y')!r}"))
        y = []
    group = t.get("group", [])
    group = [group] if isinstance(group, str) else group
    if not isinstance(group, list) or any(g not in fnames or g == x for g in group):
        problems.append(Problem(file, f"{where}.group", f"expected factor names other than x ({', '.join(fnames)}), "
                                f"got {t.get('group')!r}"))
        group = []
    for key in ("title", "file"):
        if key in t and not isinstance(t[key], str):
            problems.append(Problem(file, f"{where}.{key}", "expected a string"))
    if len(problems) > n0:
        return None
    title = t.get("title", f"{', '.join(y)} against {x}")
    out = t.get("file", f"sweep_plot{k}.png")
    return SweepPlot(x, tuple(y), tuple(group), title, out)


def _variants(factors: list[Factor], method: str, samples: int | None, seed: int | None, inputs: list) -> list:
    grid = [f for f in factors if not f.sampled]
    sampled = [f for f in factors if f.sampled]
    points: list[dict] = []
    combos = list(itertools.product(*[f.grid_values() for f in grid])) if grid else [()]
    if sampled:
        d = len(sampled)
        if method == "lhs":
            from scipy.stats import qmc
            u = qmc.LatinHypercube(d, rng=np.random.default_rng(seed)).random(samples)
        else:
            u = np.random.default_rng(seed).random((samples, d))
        cols = [f.from_unit(u[:, j]) for j, f in enumerate(sampled)]
        draws = [{f.name: float(cols[j][i]) for j, f in enumerate(sampled)} for i in range(samples)]
    else:
        draws = [{}]
    for combo in combos:
        for draw in draws:
            p = {f.name: v for f, v in zip(grid, combo)}
            p.update(draw)
            points.append(p)
    out = []
    for i, p in enumerate(points):
        targets = {f.target: p[f.name] for f in factors}
        out.append(Variant(i, run_id(targets), {f.name: p[f.name] for f in factors}, targets,
                           _overrides(factors, p, inputs)))
    return out


def _overrides(factors: list[Factor], values: dict, inputs: list) -> dict:
    """Overrides for ``run_scenario``: dotted keys as they are; input fields by rewriting the ``inputs`` array."""
    ov: dict = {}
    new_inputs = None
    for f in factors:
        if f.key is not None:
            ov[f.key] = values[f.name]
        else:
            if new_inputs is None:
                new_inputs = copy.deepcopy(inputs)
            for e in new_inputs:
                if isinstance(e, dict) and e.get("to") == f.input:
                    e[f.field] = values[f.name]
    if new_inputs is not None:
        ov["inputs"] = new_inputs
    return ov


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check the ``[sweep]`` section of a scenario file and expand it into variants."""
    path = Path(path)
    file = str(path)
    data = read_document(path).data
    problems: list[Problem] = []
    s = data.get("sweep")
    if not isinstance(s, dict):
        raise ScenarioError([Problem(file, "sweep", "missing table [sweep] with [[sweep.factors]]" if s is None
                                     else "expected a table")])
    for key in s:
        if key not in SWEEP_KEYS:
            problems.append(Problem(file, f"sweep.{key}", f"unknown key; expected one of: {', '.join(SWEEP_KEYS)}"))
    method = s.get("method", "grid")
    if method not in METHODS:
        problems.append(Problem(file, "sweep.method", f"expected one of {', '.join(METHODS)}, got {method!r}"))
        method = "grid"
    samples, seed = s.get("samples"), s.get("seed")
    if method == "grid":
        for key in ("samples", "seed"):
            if key in s:
                problems.append(Problem(file, f"sweep.{key}", f"'{key}' applies to method \"random\" or \"lhs\""))
    else:
        if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
            problems.append(Problem(file, "sweep.samples", f"method \"{method}\" needs samples = a positive integer, "
                                    f"got {samples!r}"))
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            problems.append(Problem(file, "sweep.seed", f"method \"{method}\" needs seed = a non-negative integer "
                                    f"(reproducible samples), got {seed!r}"))
    fork_at = s.get("fork_at")
    if fork_at is not None and not (_is_num(fork_at) and math.isfinite(fork_at)):
        problems.append(Problem(file, "sweep.fork_at", f"expected a time in s (a number), got {fork_at!r}"))
        fork_at = None
    name = s.get("name", path.stem)
    if not isinstance(name, str) or not name or "/" in name:
        problems.append(Problem(file, "sweep.name", f"expected a folder name, got {name!r}"))
        name = path.stem
    inputs = data.get("inputs", [])
    inputs = inputs if isinstance(inputs, list) else []
    raw_factors = s.get("factors")
    factors: list[Factor] = []
    if not isinstance(raw_factors, list) or not raw_factors:
        problems.append(Problem(file, "sweep.factors", "expected an array of tables [[sweep.factors]] (at least one)"))
    else:
        for k, t in enumerate(raw_factors):
            f = _read_factor(k, t, inputs, problems, file, method)
            if f is not None:
                factors.append(f)
        names = [f.name for f in factors]
        targets = [f.target for f in factors]
        for dup in sorted({n for n in names if names.count(n) > 1}):
            problems.append(Problem(file, "sweep.factors", f"two factors are named '{dup}'; give one a 'name'"))
        for dup in sorted({t for t in targets if targets.count(t) > 1}):
            problems.append(Problem(file, "sweep.factors", f"'{dup}' is varied by two factors"))
        if method != "grid" and factors and not any(f.sampled for f in factors):
            problems.append(Problem(file, "sweep.factors", f"method \"{method}\" needs at least one factor with a "
                                    "'range' and no 'num' (the sampled factors)"))
    metrics: list[Metric] = []
    raw_metrics = s.get("metrics", [])
    if not isinstance(raw_metrics, list):
        problems.append(Problem(file, "sweep.metrics", "expected an array of tables [[sweep.metrics]]"))
        raw_metrics = []
    for k, t in enumerate(raw_metrics):
        try:
            metrics.append(Metric.parse(t))
        except ValueError as exc:
            problems.append(Problem(file, f"sweep.metrics[{k}]", str(exc)))
    mnames = [m.name for m in metrics]
    for dup in sorted({n for n in mnames if mnames.count(n) > 1}):
        problems.append(Problem(file, "sweep.metrics", f"two metrics are named '{dup}'"))
    clash = set(mnames) & {f.name for f in factors}
    for c in sorted(clash):
        problems.append(Problem(file, "sweep.metrics", f"'{c}' names both a factor and a metric"))
    plots = []
    raw_plots = s.get("plots", [])
    if not isinstance(raw_plots, list):
        problems.append(Problem(file, "sweep.plots", "expected an array of tables [[sweep.plots]]"))
        raw_plots = []
    for k, t in enumerate(raw_plots):
        p = _read_plot(k, t, factors, problems, file)
        if p is not None:
            plots.append(p)
    if problems:
        raise ScenarioError(problems)
    spec = SweepSpec(path, name, method, samples if method != "grid" else None,
                     seed if method != "grid" else None, factors, metrics, plots, raw=copy.deepcopy(s),
                     fork_at=float(fork_at) if fork_at is not None else None)
    spec.variants = _variants(factors, method, spec.samples, spec.seed, inputs)
    ids = [v.run_id for v in spec.variants]
    if len(set(ids)) != len(ids):
        raise ScenarioError([Problem(file, "sweep", "two variants have the same values (repeated samples)")])
    return spec


__all__ = ["Factor", "Variant", "SweepPlot", "SweepSpec", "load_sweep", "run_id", "METRIC_KINDS"]
