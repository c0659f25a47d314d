""":func:`run_scenario`: run a scenario and write everything (what ``ehsm run SCENARIO [--out DIR] [--plot]`` does;
the command line itself is :mod:`ehsm.run_command`). SCENARIO is a scenario file (TOML) or an SSP package
(``.ssp``, read by :mod:`ehsm.ssp.read`, docs/ssp.md).

The run writes into ``<out>.partial`` (the CSV streamed there while it goes, readable after a kill) and then puts
that folder in place whole: a completed run replaces ``<out>`` (no file of an earlier run is left beside the new
ones) and removes the ``<out>.failed`` of an earlier run; a failed or interrupted run always goes to
``<out>.failed``, and ``<out>`` stays byte for byte as it was. So ``<out>`` only ever holds a completed run. The
``<out>.partial`` a killed run leaves is kept as ``<out>.failed`` by the next run into ``<out>``, which says so.

Output folder: ``results.csv`` / ``results.mat`` (recorded variables), ``manifest.json`` (provenance),
``quality.json`` (coupling quality), ``warnings.txt`` (the master's), ``fmu_warnings.txt`` (every message of
status Warning or worse the FMUs logged, counted in the manifest and summarised by ``ehsm run``), ``error.json`` on
failure, ``<plot>.png`` with
``--plot``, ``checkpoints/*.ckpt`` with the checkpoint options. Exit status: 0 completed or stopped by a stop
condition, 1 the run failed (the partial results are on disk), 2 the scenario is invalid or a checkpoint is refused,
130 interrupted (SIGINT; the partial results are on disk, and a checkpoint with ``--checkpoint-on-interrupt``).

Checkpoints (docs/checkpoints.md): ``--checkpoint-at``, ``--checkpoint-every``, ``--checkpoint-every-wall`` and
``--checkpoint-on-interrupt`` write them; ``--resume CHECKPOINT`` continues a run bit for bit; ``SCENARIO --from
CHECKPOINT --set ...`` runs a branch with tunable parameters or input signals changed at the checkpoint's time.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import signal
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from .files import write_atomic as _atomic

EXIT = {"completed": 0, "stopped": 0, "failed": 1, "interrupted": 130}


@dataclass
class RunResult:
    status: str
    reason: str
    out_dir: Path
    files: dict[str, Path] = field(default_factory=dict)
    recorder: object = None
    quality: dict = field(default_factory=dict)
    manifest: dict = field(default_factory=dict)
    error: dict | None = None
    message: str = ""
    fmu_warnings: dict[str, int] = field(default_factory=dict)
    """Messages of status Warning or worse each FMU logged during the run (all kept in fmu_warnings.txt)."""
    warnings: list[str] = field(default_factory=list)
    """The master's warnings (warnings.txt)."""
    fmu_log: list[str] = field(default_factory=list)
    """Every message of status Warning or worse the FMUs logged, "component: message" (fmu_warnings.txt)."""

    def warning_summary(self) -> str:
        """One line: how many warnings the FMUs logged, by component, and where they are kept."""
        if not self.fmu_warnings:
            return ""
        total = sum(self.fmu_warnings.values())
        by = ", ".join(f"{n}: {c}" for n, c in sorted(self.fmu_warnings.items()))
        return f"{total} FMU warning(s) logged ({by}); all in {self.out_dir / 'fmu_warnings.txt'}"

    @property
    def exit_code(self) -> int:
        return EXIT.get(self.status, 1)

    def column(self, name: str):
        return self.recorder.column(name)


PARTIAL, FAILED = ".partial", ".failed"
OUTPUT_FILES = {"mat": "results.mat", "error": "error.json", "manifest": "manifest.json", "quality": "quality.json",
                "warnings": "warnings.txt", "fmu_log": "fmu_warnings.txt"}


def _stage(out: Path) -> tuple[Path, bool]:
    """A fresh folder ``<out>.partial`` beside the target, written while the run goes (the streamed CSV is there
    after a kill), and whether a ``.partial`` left by a run that was killed was kept as ``<out>.failed``; one that a
    live run is writing makes this run refuse."""
    stage = out.with_name(out.name + PARTIAL)
    marker = stage / ".ehsm-run-pid"
    killed = stage.exists()
    if killed:
        try:
            pid = int(marker.read_text())
        except (OSError, ValueError):
            pid = None
        if pid is not None and pid != os.getpid() and _alive(pid):
            raise OSError(f"another run (process {pid}) is writing {stage}; wait for it or choose another --out")
        _replace(stage, out.with_name(out.name + FAILED))
    _check_writable(stage)
    marker.write_text(str(os.getpid()))
    return stage, killed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _replace(src: Path, dst: Path) -> None:
    """Move folder ``src`` to ``dst``, removing what was at ``dst`` only once ``src`` is in place."""
    old = None
    if dst.exists():
        old = dst.with_name(f".{dst.name}.old-{os.getpid()}")
        if old.exists():
            shutil.rmtree(old)
        os.replace(dst, old)
    os.replace(src, dst)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _publish(stage: Path, out: Path, completed: bool, keep_failed: bool = False) -> Path:
    """Put a finished run's folder in place: a completed (or stopped) run replaces ``out`` whole, so no file of an
    earlier run is left beside the new ones, and removes ``<out>.failed`` (unless ``keep_failed``: the rows of a
    killed run this run has just kept there); a failed or interrupted run goes to ``<out>.failed`` (replacing an
    earlier failed run), and ``out`` stays as it was."""
    try:
        (stage / ".ehsm-run-pid").unlink()
    except OSError:
        pass
    failed = out.with_name(out.name + FAILED)
    target = out if completed else failed
    _replace(stage, target)
    if completed and not keep_failed and failed.exists():
        shutil.rmtree(failed, ignore_errors=True)
    return target


FMU_STEP_SECONDS = 60e-6
"""Wall time of one FMU's communication step with its exchange, for the a-priori estimate of a run's duration:
the order of the figures measured here (bench/cosim.py: about 80 us per FMU and step for the servo axis, 50-150 us
depending on the FMU and the load). An estimate, not a promise: it only has to tell minutes from days."""
CSV_BYTES_PER_VALUE = 24
"""A recorded value in results.csv: repr of a double (up to 23 characters) and its separator."""
LIMITS = {"wall_s": 3600.0, "result_bytes": 2 ** 30}
"""Above either estimate a run needs ``--yes`` (``yes=True``)."""


def scale_estimate(system) -> dict:
    """A-priori estimate of a run's wall time and result size, from its schedule and recording (upper bounds for
    the variable-step algorithms, which take at most one step per tick)."""
    from .algorithms import algorithm_class, tick_length

    exp = system.experiment
    ticks = (exp.stop - exp.start) / tick_length(exp)
    steps = round(ticks if algorithm_class(exp).variable_step else (exp.stop - exp.start) / exp.step)
    rows = steps / system.recording.decimation + 1
    values = rows * (len(system.recording.variables) + 1)
    per_value = CSV_BYTES_PER_VALUE * ("csv" in system.recording.formats) + 8 * ("mat" in system.recording.formats)
    return {"steps": steps, "wall_s": steps * len(system.components) * FMU_STEP_SECONDS,
            "result_bytes": values * per_value}


def _check_scale(system) -> None:
    """Refuse, before anything is instantiated, a run whose estimated wall time or result size is beyond
    :data:`LIMITS` (the estimate and the keys to change are in the message; ``--yes`` runs it anyway)."""
    from .errors import ScenarioError

    est = scale_estimate(system)
    over = []
    if est["wall_s"] > LIMITS["wall_s"]:
        over.append(f"about {est['wall_s'] / 3600:.3g} h of wall time ({est['steps']:.3g} steps of "
                    f"{len(system.components)} FMUs)")
    if est["result_bytes"] > LIMITS["result_bytes"]:
        over.append(f"about {est['result_bytes'] / 2 ** 30:.3g} GB of results")
    if over:
        raise ScenarioError([system.problem("experiment.stop", "this run would take " + " and write ".join(over)
                                            + "; pass --yes to run it anyway, or shorten experiment.stop, lengthen "
                                            "experiment.step or raise recording.decimation",
                                            ("experiment.start", "experiment.step", "recording.decimation",
                                             "recording.variables"))])


def _check_writable(out: Path) -> None:
    """Create the output folder and probe it before running, so a long run never ends unable to write."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-probe-", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OSError(exc.errno, f"the output folder {out} is not writable: {exc.strerror or exc}") from None


def _json(path: Path, data) -> Path:
    text = json.dumps(data, indent=2, default=str) + "\n"
    return _atomic(path, lambda tmp: tmp.write_text(text))


def _execute(system, progress, handle_sigint: bool, stream: Path | None = None, checkpoints=None,
             checkpoint_meta=None, resume=None, fork=None):
    """Run the system; ``progress``: False, True, or the Progress observer that already reported earlier phases;
    ``stream``: the CSV the recorder writes while the run goes; ``checkpoints``, ``checkpoint_meta``, ``resume``,
    ``fork``: as :class:`~ehsm.execution.Execution` takes them."""
    from .execution import Execution
    from .observers import BondMonitor, Progress, Recorder

    rec = Recorder(system.recording.variables, system.recording.decimation, stream=stream)
    bonds = BondMonitor(system.bonds) if system.bonds else None
    if progress is True:
        progress = Progress()
    obs = [rec] + ([bonds] if bonds else []) + ([progress] if progress else [])
    ex = Execution(system, obs, checkpoints=checkpoints, checkpoint_meta=checkpoint_meta, resume=resume, fork=fork)
    old = None
    if handle_sigint:
        def on_sigint(signum, frame):
            ex.interrupted = True
        try:
            old = signal.signal(signal.SIGINT, on_sigint)
        except ValueError:
            old = None
    try:
        result = ex.run()
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
    return ex, result, rec, bonds


def run_scenario(path, out_dir=None, plot: bool = False, overrides: dict | None = None, models=None,
                 progress: bool | None = None, step_halving: bool | None = None,
                 handle_sigint: bool = False, yes: bool = False, checkpoints: dict | None = None,
                 resume=None, start_from=None, override_sources: dict[str, str] | None = None) -> RunResult:
    """Validate and run a scenario, write results, manifest, quality report (and plots) into ``out_dir``
    (default ``results/<scenario name>``). Raises :class:`~ehsm.errors.ScenarioError` for an invalid scenario;
    a run that fails returns a RunResult with status ``failed`` and everything up to the failure on disk.

    Checkpoints (docs/checkpoints.md): ``checkpoints`` = {"at": times, "every": s, "every_wall": s,
    "on_interrupt": bool, "halt_after_last": bool} writes them into ``<out>/checkpoints``; ``resume`` (a checkpoint
    file or :class:`~ehsm.checkpoint.Checkpoint`) continues the run it was taken from (``path`` may be None: the
    checkpoint's scenario), bit for bit; ``start_from`` runs a branch from it with ``overrides`` applied at its time
    (tunable parameters and input signals only). Both raise :class:`~ehsm.checkpoint.CheckpointError` for a
    checkpoint they refuse. ``override_sources`` names each override in problems (key -> label, such as ``--set
    KEY=VALUE``; :func:`ehsm.scenario.reader.override_labels`)."""
    from .checkpoint import CheckpointError
    from .observers import Progress

    ckpt, ckpt_source, new_overrides = None, None, None
    labels = dict(override_sources or {})
    if resume is not None and start_from is not None:
        raise CheckpointError("--resume continues a run and --from branches from one: give one of them")
    if resume is not None or start_from is not None:
        ckpt, ckpt_source = _read_checkpoint(resume if resume is not None else start_from)
        stored = ckpt.meta.get("identity", {}).get("scenario", {})
        if path is None:
            path = stored.get("path")
        if resume is not None and overrides:
            raise CheckpointError(f"{ckpt_source}: --resume continues the run as it was checkpointed (overrides "
                                  f"{json.dumps(stored.get('overrides', {}))}); to change something from there, "
                                  f"use --from CHECKPOINT --set KEY=VALUE")
        before = stored.get("overrides", {})
        new_overrides = {k: v for k, v in (overrides or {}).items()
                         if k not in before or json.dumps(before[k]) != json.dumps(v)}
        overrides = {**before, **new_overrides}
        labels = {**{k: f"override {k} = {v!r} of the run checkpointed in {ckpt_source}" for k, v in before.items()},
                  **labels}
    if path is None:
        from .errors import Problem, ScenarioError
        raise ScenarioError([Problem("ehsm run", "SCENARIO", "no scenario given (a scenario file, or --resume "
                                                             "CHECKPOINT)")])

    out = Path(out_dir) if out_dir is not None else Path("results") / Path(path).stem
    if out.exists() and not out.is_dir():
        raise OSError(f"--out {out} is a file, not a folder: name a folder for the results")
    if not Path(path).is_file():
        from .errors import Problem, ScenarioError
        raise ScenarioError([Problem(str(path), "-", "no such file" if not Path(path).exists()
                                     else "not a file (a scenario .toml or an .ssp package)")])
    if progress is None:
        progress = sys.stderr.isatty()
    if progress:
        progress = Progress()
        progress.phase(f"reading {path}")
    had_results = out.is_dir() and any(out.iterdir())
    stage, killed = _stage(out)
    fork, fork_info = None, None
    try:
        system = _load_system(path, overrides, models, stage, labels)
        if not yes:
            _check_scale(system)
        schedule = _schedule(checkpoints, system, stage, ckpt)
        if ckpt is not None:
            from .checkpoint import check_identity
            check_identity(ckpt, system, ckpt_source, overrides if resume is not None else None)
            _check_restorable(system, f"{ckpt_source}: refused")
            if start_from is not None:
                fork, fork_info = _fork_changes(ckpt, ckpt_source, system, new_overrides, path, models, stage,
                                                labels)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if progress:
            progress.finish(None)   # stops listening to numba's compilations
        raise
    csv_stream = stage / "results.csv" if "csv" in system.recording.formats else None
    from .checkpoint import metadata

    try:
        ex, result, rec, bonds = _execute(system, progress, handle_sigint, csv_stream, schedule,
                                          lambda tick, t, why: metadata(system, overrides, tick, t, why), ckpt, fork)
    except CheckpointError as exc:
        shutil.rmtree(stage, ignore_errors=True)
        raise CheckpointError(f"{ckpt_source}: refused: {exc}") from None
    for ref, value in ex.fork_before.items():
        fork_info["changed_parameters"][str(ref)]["before"] = value
    out_final = out
    out = stage
    files: dict[str, Path] = {}
    write_errors: list[str] = []

    def save(key: str, write) -> None:
        """Write one output file atomically; a failure (disk full, folder not writable) is recorded and the
        other files are still attempted, smallest first after the results."""
        try:
            files[key] = write()
        except OSError as exc:
            write_errors.append(f"cannot write {OUTPUT_FILES.get(key, key)}: {exc.strerror or exc}")

    if csv_stream is not None:
        if rec.write_error is None:
            files["csv"] = csv_stream
        else:
            exc = rec.write_error
            write_errors.append(f"cannot write {exc.filename or csv_stream.name}: {exc.strerror or exc} (it holds "
                                f"the rows written before; the run went on)")
    if "mat" in system.recording.formats:
        save("mat", lambda: _atomic(out / "results.mat", rec.write_mat))
    warnings, fmu_warnings, quality, manifest = _outcome(path, system, overrides, models, ex, result, rec, bonds,
                                                         step_halving, out)
    manifest["checkpoints"] = {"written": [str(Path(p).relative_to(stage)) for p in ex.checkpoints_written],
                               "resumed_from": None if ckpt is None else {
                                   "file": ckpt_source, "time": ckpt.time, "tick": ckpt.tick,
                                   "mode": "resume" if resume is not None else "branch", "branch": fork_info}}
    status, reason, message = result.status, result.reason, result.message
    if write_errors:
        manifest["write_errors"] = list(write_errors)
    if result.error is not None or result.status == "failed" or write_errors:
        save("error", lambda: _json(out / "error.json", {
            "status": result.status, "reason": result.reason, "error": result.error, "message": result.message,
            "last_good_time": rec.data[-1, 0] if rec.n else None, "write_errors": write_errors}))
    save("manifest", lambda: _json(out / "manifest.json", manifest))
    save("quality", lambda: _json(out / "quality.json", quality))
    text = "\n".join(warnings) + ("\n" if warnings else "")
    save("warnings", lambda: _atomic(out / "warnings.txt", lambda tmp: tmp.write_text(text)))
    log_text = "".join(f"{name}: {line}\n" for name, (_, lines) in fmu_warnings.items() for line in lines)
    save("fmu_log", lambda: _atomic(out / "fmu_warnings.txt", lambda tmp: tmp.write_text(log_text)))
    if plot and system.plots and rec.n:
        try:
            from .plotting import plot_run

            for k, f in enumerate(plot_run(system, rec, out)):
                files[f"plot{k}"] = f
        except OSError as exc:
            write_errors.append(f"cannot write a plot: {exc.strerror or exc}")
    if write_errors:
        message = (message + "\n" if message else "") + "\n".join(write_errors)
        if status != "interrupted":
            status = "failed"
            reason = (f"{reason}; " if result.status == "failed" else "") + \
                f"the results could not all be written ({write_errors[0]})"
    final = _publish(stage, out_final, status in ("completed", "stopped"), killed)
    files = {k: final / Path(f).name for k, f in files.items()}
    for k, p in enumerate(ex.checkpoints_written):
        files[f"checkpoint{k}"] = final / Path(p).relative_to(stage)
    notes = []
    if final != out_final and had_results:
        notes.append(f"the earlier results in {out_final} are kept; this run's are in {final}")
    if killed and final == out_final:
        notes.append(f"the rows of a run killed before this one (left in {out_final.name}{PARTIAL}) are kept in "
                     f"{out_final}{FAILED}")
    message = "\n".join(([message] if message else []) + notes)
    return RunResult(status, reason, final, files, rec, quality, manifest, result.error, message,
                     {name: count for name, (count, _) in fmu_warnings.items()}, warnings,
                     [f"{name}: {line}" for name, (_, lines) in fmu_warnings.items() for line in lines])


def _outcome(path, system, overrides, models, ex, result, rec, bonds, step_halving, scratch: Path):
    """What a finished run says besides its time series: the master's warnings, each FMU's logged warnings
    (component -> (count, lines)), the quality report (with the step-halving estimate when asked for; its rerun
    unpacks an SSP package into ``scratch``) and the manifest. Nothing is written."""
    from .observers import build_manifest, compare_runs
    from .algorithms import algorithm_class
    from .control import control_summary
    from .observers.quality import THRESHOLDS, VERDICTS, coupling_advice, judge_accuracy

    warnings = [str(w) for w in system.warnings] + list(ex.algorithm.notes)
    for s in ex.slaves:
        warnings += [f"{s.name}: {w}" for w in getattr(s, "warnings", [])]
    fmu_warnings = {s.name: s.logged_warnings() for s in ex.slaves}
    fmu_warnings = {name: w for name, w in fmu_warnings.items() if w[0]}
    quality = {"algorithm": system.experiment.algorithm, "status": result.status,
               "counters": dict(ex.algorithm.stats), "notes": list(ex.algorithm.notes),
               "algebraic_loops": system.loops, "bonds": bonds.report() if bonds else [],
               "thresholds": [vars(th) for th in THRESHOLDS]}
    quality["verdict"] = max((b["verdict"] for b in quality["bonds"]), key=VERDICTS.index, default="ok")
    exp = system.experiment
    quality["advice"] = coupling_advice(quality["bonds"], exp.step, exp.stop - exp.start,
                                        algorithm_class(exp).variable_step)
    if result.status in ("completed", "stopped"):
        quality["control"] = control_summary(system, rec)
    want_halving = system.quality.get("step_halving", False) if step_halving is None else step_halving
    if want_halving and result.status in ("completed", "stopped"):
        quality["step_halving"] = _step_halving(path, system, overrides, models, rec, scratch, compare_runs)
        targets = system.quality.get("accuracy")
        if targets:
            judge_accuracy(quality, targets, exp.step, exp.stop - exp.start)
    settings = ex.settings() if ex.exchange is not None else {"algorithm": system.experiment.algorithm}
    manifest = build_manifest(system, result, settings, overrides)
    manifest["line_delays"] = list(system.line_delays)
    manifest["rest_pressures"] = list(system.rest_pressures)
    manifest["fmu_warnings"] = {name: count for name, (count, _) in fmu_warnings.items()}
    return warnings, fmu_warnings, quality, manifest


def _read_checkpoint(source):
    """(checkpoint, name for messages) from a file or a :class:`~ehsm.checkpoint.Checkpoint` (or its bytes, as a
    sweep ships it to its workers)."""
    from .checkpoint import Checkpoint, decode, read

    if isinstance(source, Checkpoint):
        return source, "the checkpoint"
    if isinstance(source, (bytes, bytearray)):
        return decode(bytes(source), "the checkpoint"), "the checkpoint"
    return read(Path(source)), str(source)


def _check_restorable(system, what: str) -> None:
    """Refuse, before running, checkpoints with a component whose model cannot save and restore its state."""
    from .checkpoint import CheckpointError

    bad = [f"component '{n}' ({c.info.name}) cannot " + ("get and set its state (canGetAndSetFMUstate = false)"
           if not c.info.can_get_set_state else "serialize its state (canSerializeFMUstate = false)")
           for n, c in system.components.items() if not (c.info.can_get_set_state and c.info.can_serialize_state)]
    if bad:
        raise CheckpointError(f"{what}: " + "; ".join(bad))


def _schedule(options: dict | None, system, stage: Path, ckpt):
    """The checkpoint schedule of ``options`` (None when no checkpoint is asked for), checked against the run:
    times inside it, positive periods, every component able to serialize its state."""
    from .checkpoint import Schedule
    from .errors import Problem, ScenarioError

    if not options:
        return None
    exp = system.experiment
    begin = ckpt.time if ckpt is not None else exp.start
    at = tuple(sorted(float(t) for t in options.get("at") or ()))
    problems = [Problem("--checkpoint-at", f"{t:g}", f"not inside the run ({begin:g} s, {exp.stop:g} s): a checkpoint "
                        "is written at the first communication point at or after it and before the stop time")
                for t in at if not begin < t < exp.stop]
    for key, name in (("every", "--checkpoint-every"), ("every_wall", "--checkpoint-every-wall")):
        v = options.get(key)
        if v is not None and not (v > 0 and math.isfinite(v)):
            problems.append(Problem(name, f"{v}", "expected a positive number of seconds"))
    if problems:
        raise ScenarioError(problems)
    sch = Schedule(stage / "checkpoints", at, options.get("every"), options.get("every_wall"),
                   bool(options.get("on_interrupt")), bool(options.get("halt_after_last")))
    if not sch.active:
        return None
    _check_restorable(system, "no checkpoint can be written")
    return sch


FORKABLE = "tunable parameters (causality parameter, variability tunable), inputs no connection or signal drives, " \
           "and input signals ([[inputs]])"


def _fork_changes(ckpt, source: str, system, new_overrides: dict, path, models, stage: Path, labels: dict):
    """What a branch from ``ckpt`` changes at its time: the assignments to set (VarRef -> value) and a summary
    for the manifest (each parameter's ``before`` is filled in by the run, from the value its FMU holds at the
    checkpoint). Only :data:`FORKABLE` may differ from the run the checkpoint was taken from; an input signal
    that differs before the checkpoint's time is noted (the checkpoint run's values stand up to it)."""
    from .errors import ScenarioError
    from .varref import VarRef

    problems = []
    for key in new_overrides:
        parts = key.split(".")
        if key == "inputs" or (len(parts) == 4 and parts[0] == "components" and parts[2] == "parameters"):
            continue
        problems.append(system.problem(key, f"fixed at the checkpoint's time ({ckpt.time:.9g} s): a branch can "
                                            f"change {FORKABLE}"))
    driven = {str(c.dst) for c in system.connections} | {str(i.target) for i in system.inputs}
    prefix = ckpt.meta["identity"]["components"]
    fork, changed = {}, {}
    for name, comp in system.components.items():
        before = prefix[name].get("parameters", {})
        for var, value in comp.parameters.items():
            if var in before and json.dumps(before[var]) == json.dumps(value):
                continue
            v = comp.info.variables[var]
            ref = f"{name}.{var}"
            tunable = v.causality == "parameter" and v.variability == "tunable"
            if not (tunable or (v.causality == "input" and ref not in driven)):
                problems.append(system.problem(f"components.{name}.parameters.{var}",
                                               f"'{ref}' has causality {v.causality}, variability {v.variability}: "
                                               f"it cannot change at the checkpoint's time ({ckpt.time:.9g} s); a "
                                               f"branch can change {FORKABLE}"))
                continue
            fork[VarRef(name, var)] = value
            changed[ref] = {"before": None, "after": value}
    if problems:
        raise ScenarioError(problems)
    differ = []
    if any(k == "inputs" for k in new_overrides):
        prefix_system = _load_system(path, ckpt.meta["identity"]["scenario"]["overrides"], models, stage, labels)
        old = {str(i.target): i.signal for i in prefix_system.inputs}
        from .algorithms import TimeBase, tick_length
        exp = system.experiment
        dt = tick_length(exp)
        tb = TimeBase(exp.start, dt, int(round((exp.stop - exp.start) / dt)))
        for i in system.inputs:
            sig = old.get(str(i.target))
            first = next((tb.time(k) for k in range(ckpt.tick) if sig is None or sig(tb.time(k)) != i.signal(tb.time(k))),
                         None)
            if first is not None:
                differ.append({"input": str(i.target), "first_difference_s": first})
    return fork, {"changed_parameters": changed, "inputs_differing_before": differ}


def _load_system(path, overrides, models, out: Path, labels: dict[str, str] | None = None):
    """A scenario file (TOML), or an SSP package (``.ssp``, docs/ssp.md) unpacked into ``out/ssp``; ``labels``
    name the overrides in problems."""
    if Path(path).suffix.lower() == ".ssp":
        from .ssp.read import load_ssp

        _check_writable(out)
        return load_ssp(path, out / "ssp", overrides, models, labels)
    from .scenario.system import load_system

    return load_system(path, overrides, models, labels)


def _step_halving(path, system, overrides, models, rec, out, compare_runs) -> dict:
    """Rerun at H/2 (tolerances / 4 for the variable-step scheme, whose step scales as tol^(1/2)) recording the
    same variables on the same time points, and compare."""
    from .algorithms import algorithm_class

    exp = system.experiment
    algorithm = algorithm_class(exp)
    if algorithm.step_halving_unsupported:
        return {"skipped": algorithm.step_halving_unsupported}
    ov = dict(overrides or {})
    ov.update(algorithm.step_halving_overrides(exp))
    if not algorithm.variable_step:
        ov["recording.decimation"] = 2 * system.recording.decimation
    ov["recording.variables"] = [str(v) for v in system.recording.variables]
    fine_sys = _load_system(path, ov, models, out)
    fine_sys.plots = []
    _, res, fine, _ = _execute(fine_sys, False, False)
    out = compare_runs(rec, fine, order=1)
    out["fine_run_status"] = res.status
    out["fine_step"] = exp.step / 2
    return out
