"""The public Python API: :func:`simulate` runs a scenario and returns a :class:`Result`, as ``ehsm run`` does (the
command is a thin layer over it) and in the manner of ``fmpy.simulate_fmu``::

    import ehsm
    r = ehsm.simulate("scenarios/fig13_open_loop.toml", stop=0.05)
    r.status, r.verdict, r.timeseries["time"][-1], r[r.timeseries.dtype.names[1]].max()
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

DEFAULT_OUT = "<results/SCENARIO>"
"""``out=DEFAULT_OUT``: write into ``results/<scenario name>`` as ``ehsm run`` does without ``--out``."""


@dataclass
class Result:
    """The outcome of :func:`simulate`.

    ``status``: ``completed``, ``stopped`` (a stop condition), ``failed`` (a slave or the algorithm failed, or the
    results could not all be written; the time series up to the failure is kept) or ``interrupted``; ``reason``
    and ``message`` say why. ``timeseries``: a numpy structured array with a field ``time`` and one per recorded
    variable (``r.timeseries["motor.theta"]``, or ``r["motor.theta"]``; ``pandas.DataFrame(r.timeseries)`` takes
    it as it is). ``quality``: the coupling-quality report (``quality.json``; ``verdict`` is its worst bond
    verdict, ``ok`` when there is no bond). ``manifest``: the provenance (``manifest.json``: FMU hashes, settings,
    line delays, versions). ``warnings``: the master's; ``fmu_warnings``: per component, how many messages of
    status Warning or worse it logged, and ``fmu_log`` the messages. ``out_dir`` and ``files``: where the results
    were written (None and {} for a run kept in memory).
    """

    status: str
    reason: str
    timeseries: np.ndarray
    quality: dict
    manifest: dict
    warnings: list[str] = field(default_factory=list)
    fmu_warnings: dict[str, int] = field(default_factory=dict)
    fmu_log: list[str] = field(default_factory=list)
    error: dict | None = None
    message: str = ""
    out_dir: Path | None = None
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def verdict(self) -> str:
        return self.quality.get("verdict", "ok")

    @property
    def ok(self) -> bool:
        """True for a run that reached its stop time or a stop condition."""
        return self.status in ("completed", "stopped")

    @property
    def exit_code(self) -> int:
        """The status of ``ehsm run``: 0 completed or stopped, 1 failed, 130 interrupted."""
        from .runner import EXIT

        return EXIT.get(self.status, 1)

    @property
    def steps(self) -> int:
        return self.manifest.get("steps", 0)

    @property
    def wall_time(self) -> float:
        """Seconds the execution took (loading and writing excluded)."""
        return self.manifest.get("wall_time_s", 0.0)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.timeseries[name]

    def warning_summary(self) -> str:
        """One line: how many warnings the FMUs logged, by component, and where they are kept."""
        if not self.fmu_warnings:
            return ""
        total = sum(self.fmu_warnings.values())
        by = ", ".join(f"{n}: {c}" for n, c in sorted(self.fmu_warnings.items()))
        where = self.out_dir / "fmu_warnings.txt" if self.out_dir is not None else "Result.fmu_log"
        return f"{total} FMU warning(s) logged ({by}); all in {where}"


def timeseries(recorder) -> np.ndarray:
    """A recorder's rows as a structured array: ``time`` and one float64 field per recorded variable (a copy)."""
    names = ["time", *recorder.variables]
    data = (np.ascontiguousarray(recorder.data, dtype=np.float64) if hasattr(recorder, "buf")  # started
            else np.zeros((0, len(names))))
    return data.view(np.dtype([(n, np.float64) for n in names])).reshape(len(data)).copy()


def simulate(scenario: str | Path | None, *, overrides: dict | None = None, step: float | None = None,
             stop: float | None = None, record: list[str] | None = None, out: str | Path | None = None,
             fmu_dir: str | Path | None = None, plot: bool = False, progress: bool | None = False,
             step_halving: bool | None = None, yes: bool = False,
             models: dict[str, Callable[..., Any]] | None = None, checkpoints: dict | None = None,
             resume=None, start_from=None, handle_sigint: bool = False, sources: dict[str, str] | None = None
             ) -> Result:
    """Validate and run a co-simulation scenario; return its time series, status, quality verdicts and manifest.

    ============= ============================================================================================
    Argument      Description
    ============= ============================================================================================
    scenario      scenario file (TOML, scenarios/README.md) or SSP package (``.ssp``, docs/ssp.md), or the name
                  of a shipped scenario (``"default"``: :mod:`ehsm.shipped`); None with ``resume`` (the
                  checkpoint's scenario)
    overrides     scenario keys to change before validation, dotted: ``{"experiment.stop": 0.5,
                  "components.pid.parameters.Kp": 20.0}`` (``ehsm run --set``)
    step          communication step in s (``experiment.step``; ``ehsm run --step``)
    stop          stop time in s (``experiment.stop``)
    record        variables to record, ``"component.variable"`` (``recording.variables``; default the
                  scenario's; the variables of its ``[[plots]]`` are recorded as well)
    out           folder for results.csv/.mat, manifest.json, quality.json, warnings (written as the run goes,
                  put in place whole at the end, ``ehsm run --out``); :data:`DEFAULT_OUT` for
                  ``results/<scenario name>``; None (default): keep everything in memory, write nothing
    fmu_dir       take every FMU from this folder (same file names), e.g. ``dist/fmi3``; default
                  ``$EHSM_FMU_DIR``, and for a shipped scenario named by its name ``./dist``
    plot          write the scenario's ``[[plots]]`` as PNG into ``out`` (needs ``out``)
    progress      progress lines on stderr (None: when stderr is a terminal)
    step_halving  add the step-halving error estimate to ``quality`` (None: the scenario's
                  ``quality.step_halving``)
    yes           run even when the estimated wall time is above 1 h or the results above 1 GB
    models        names usable as ``model = "name"`` in the scenario -> slave factories (Python slaves)
    checkpoints   ``{"at": [t, ...], "every": s, "every_wall": s, "on_interrupt": bool}`` (docs/checkpoints.md;
                  needs ``out``)
    resume        a checkpoint (file or :class:`~ehsm.checkpoint.Checkpoint`) to continue, bit for bit (needs
                  ``out``)
    start_from    a checkpoint to branch from with ``overrides`` applied at its time (needs ``out``)
    handle_sigint SIGINT ends the run at the next step with status ``interrupted`` instead of raising
                  KeyboardInterrupt
    sources       how problems name what caused them, by argument name or override key (``ehsm run`` gives
                  ``{"step": "--step 0.001", "experiment.stop": "--set experiment.stop=0.5"}``); default: the
                  argument (``step=0.001``, ``overrides['experiment.stop'] = 0.5``)
    ============= ============================================================================================

    Raises :class:`~ehsm.errors.ScenarioError` (every problem of an invalid scenario at once, before anything
    runs), :class:`~ehsm.checkpoint.CheckpointError` for a checkpoint refused, ``OSError`` when ``out`` is not
    writable, ``ValueError`` for arguments that need ``out``. A failed run is not an exception: it returns a
    Result with status ``failed`` and the time series up to the failure. The same scenario and arguments give
    the same time series, bit for bit, with or without ``out`` and as ``ehsm run``.
    """
    names = dict(sources or {})
    ov = dict(overrides or {})
    labels = {k: names.get(k, f"overrides[{k!r}] = {v!r}") for k, v in ov.items()}
    for arg, key, value in (("step", "experiment.step", step), ("stop", "experiment.stop", stop),
                            ("record", "recording.variables", None if record is None else list(record))):
        if value is not None:
            ov[key] = value
            labels[key] = names.get(arg, f"{arg}={value!r}")
    given_dir = fmu_dir
    if scenario is not None:
        from .shipped import resolve

        scenario, fmu_dir = resolve(scenario, fmu_dir)
    if fmu_dir is not None and scenario is not None:
        from .shipped import fmu_dir_source
        from .scenario.reader import fmu_dir_overrides

        moved = fmu_dir_overrides(scenario, fmu_dir)
        label = names.get("fmu_dir", f"fmu_dir={str(given_dir)!r}") if given_dir is not None else fmu_dir_source()
        ov = {**moved, **ov}
        labels = {**{k: label for k in moved}, **labels}
    if out is None:
        needs = [name for name, given in (("plot", plot), ("checkpoints", checkpoints), ("resume", resume),
                                           ("start_from", start_from)) if given]
        if needs:
            raise ValueError(f"{', '.join(needs)} write(s) into the output folder: give out=")
        return _in_memory(scenario, ov, models, progress, step_halving, yes, handle_sigint, labels)
    from .runner import run_scenario

    res = run_scenario(scenario, None if out == DEFAULT_OUT else out, plot, ov, models, progress, step_halving,
                       handle_sigint, yes, checkpoints, resume, start_from, labels)
    return Result(res.status, res.reason, timeseries(res.recorder), res.quality, res.manifest, res.warnings,
                  res.fmu_warnings, res.fmu_log, res.error, res.message, res.out_dir, res.files)


def _in_memory(scenario, overrides, models, progress, step_halving, yes, handle_sigint, labels) -> Result:
    """The run of :func:`~ehsm.runner.run_scenario` without its files: the recorder keeps the rows, nothing is
    streamed; an SSP package is unpacked into a temporary folder removed afterwards."""
    import sys
    import tempfile

    from . import runner
    from .errors import Problem, ScenarioError
    from .observers import Progress

    if scenario is None or not Path(scenario).is_file():
        raise ScenarioError([Problem(str(scenario), "-", "no such file" if scenario is None or not
                                     Path(scenario).exists() else "not a file (a scenario .toml or an .ssp package)")])
    if progress is None:
        progress = sys.stderr.isatty()
    with tempfile.TemporaryDirectory(prefix="ehsm-simulate-") as scratch:
        scratch = Path(scratch)
        if progress:
            progress = Progress()
            progress.phase(f"reading {scenario}")
        try:
            system = runner._load_system(scenario, overrides, models, scratch, labels)
            if not yes:
                runner._check_scale(system)
        except BaseException:
            if progress:
                progress.finish(None)
            raise
        ex, result, rec, bonds = runner._execute(system, progress, handle_sigint)
        warnings, fmu_warnings, quality, manifest = runner._outcome(scenario, system, overrides, models, ex, result,
                                                                    rec, bonds, step_halving, scratch)
    manifest["checkpoints"] = {"written": [], "resumed_from": None}
    return Result(result.status, result.reason, timeseries(rec), quality, manifest, warnings,
                  {name: count for name, (count, _) in fmu_warnings.items()},
                  [f"{name}: {line}" for name, (_, lines) in fmu_warnings.items() for line in lines],
                  result.error, result.message)


__all__ = ["simulate", "Result", "DEFAULT_OUT", "timeseries"]
