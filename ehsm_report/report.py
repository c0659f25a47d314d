"""``ehsm report``: rerun every result of the paper and regenerate ``docs/validation.md`` with its figures.

The scenarios ``scenarios/fig*.toml`` and ``scenarios/default.toml`` run through the real FMUs and the master
(:func:`ehsm.runner.run_scenario`); the monolithic reference model (:mod:`ehsm_physics.reference`, scipy Radau
at rtol 1e-8) gives the ground truth the co-simulation is measured against. Runs go to a process pool (``--jobs``);
a progress line with the overall ETA is printed as each one finishes and at least every minute. The document records
the SHA-256 of every scenario file it was produced from and one digest of the code its figures depend on
(:func:`ehsm_report.paper.source_digest`), so a test can tell whether the committed report still matches the
scenarios and the physics without a regeneration (its header states how long that took, measured, and the load).

Interrupting: Ctrl-C (SIGINT) or SIGTERM cancels the queued runs, ends the worker processes (which ignore SIGINT
themselves, so a terminal's Ctrl-C reaching the whole process group prints no traceback from them) and exits 130
(SIGTERM: 143); the document and its figures are only written after every run has finished, each file atomically,
so an interrupted report leaves the previous ``docs/validation.md`` as it was. ``--only PATTERN`` runs the jobs
whose keys match (shell patterns, ``--list`` shows the keys with what each runs) and writes no document unless
``--out`` is given; such a partial document holds only the sections whose runs were made.

Files: the scenarios are the shipped ones (package data, :mod:`ehsm.scenario.shipped`); their FMUs come from
``--fmu-dir``, ``$EHSM_FMU_DIR`` or ``./dist`` (a missing one is refused before anything runs, saying how to build it);
the runs go to ``--work``, else under the document's folder when ``--out`` is given (``DIR/runs``), else
``results/report``; the document to ``--out DIR`` (``DIR/validation.md``, figures in ``DIR/validation/``) or, in a
checkout's root, ``docs/validation.md``. Nothing is written into the installation.

Part of the application :mod:`ehsm_report`, not of the master ``ehsm``; the paper's constants are in
:mod:`ehsm_report.paper`. Step metrics: :mod:`ehsm.results.metrics`. PD-PI tuning: ``tools/tune_pdpi.py`` (its log, if
present, is ``docs/validation/tune_pdpi.json``; the report reads it, it does not rerun the search).
"""
from __future__ import annotations

import fnmatch
import os
import signal
import sys
import time
from pathlib import Path

from .analysis import write_atomic
from .document import build_document
from .jobs import describe, jobs
from .paper import scenario_hashes, sha256, source_digest
from .pool import _SIGNALLED, Interrupted, _raise_interrupted, execute


DEFAULT_DOC = Path("docs") / "validation.md"
"""The document a report without --out writes: the repository's, relative to the working directory (the root of
a checkout). An installed ehsm writes nothing into its own installation: elsewhere, --out is required."""


def add_arguments(parser) -> None:
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="folder for the document (DIR/validation.md) and its figures (DIR/validation/), or a "
                             ".md file (figures beside it); default docs/validation.md in a checkout's root; with "
                             "--only, no document unless given")
    parser.add_argument("--work", default=None, metavar="DIR",
                        help="folder for the runs' outputs (default: runs/ beside the document with --out, else "
                             "results/report)")
    parser.add_argument("--fmu-dir", metavar="DIR", default=None,
                        help="folder holding the FMUs (default $EHSM_FMU_DIR, else ./dist, where `ehsm build` "
                             "writes)")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--only", action="append", default=[], metavar="PATTERN",
                        help="run only the jobs whose key matches this shell pattern (repeatable), e.g. 'fig02' or "
                             "'ref17_*'; see --list")
    parser.add_argument("--list", action="store_true",
                        help="list the job keys (those of --only when given), with the scenario or reference each "
                             "runs and what for, and exit")


def _load() -> str:
    try:
        return ", load average {:.1f} / {:.1f} / {:.1f} (1, 5, 15 min) at the end".format(*os.getloadavg())
    except OSError:
        return ""


def document_path(out: str | None, only: list[str]) -> Path | None:
    """The document to write: ``--out`` (a folder gets ``validation.md``), else :data:`DEFAULT_DOC` (None with
    ``--only``); ValueError saying what to do when there is no default here."""
    if out:
        return Path(out) if Path(out).suffix == ".md" else Path(out) / "validation.md"
    if only:
        return None
    if not DEFAULT_DOC.parent.is_dir():
        raise ValueError(f"no {DEFAULT_DOC.parent}/ in {Path.cwd()} (the default document is the "
                         f"checkout's {DEFAULT_DOC}): give --out DIR for the document and its figures")
    return DEFAULT_DOC


def work_path(work: str | None, out: str | None) -> Path:
    """The runs' folder: ``--work``, else ``runs/`` in the folder of the ``--out`` document, else results/report."""
    if work:
        return Path(work)
    if out:
        return (Path(out).parent if Path(out).suffix == ".md" else Path(out)) / "runs"
    return Path("results") / "report"


def listing(J: list[dict]) -> str:
    """``--list``: one line per job, its key, the scenario file or reference it runs, and what it is for."""
    rows = [(j["key"], *describe(j)) for j in J]
    w0, w1 = (max(len(r[k]) for r in rows) for k in (0, 1))
    return "\n".join(f"{k:<{w0}}  {src:<{w1}}  {what}" for k, src, what in rows)


def missing_fmus(J: list[dict], fmu_dir: Path) -> list[str]:
    """The FMU files the co-simulation jobs need that ``fmu_dir`` does not hold."""
    return sorted(n for n in _needed(J) if not (fmu_dir / n).is_file())


def stale_fmus(J: list[dict], fmu_dir: Path) -> list[str]:
    """The FMUs the co-simulation jobs need whose bundled physics (``resources/ehsm_physics/*.py``) is not this
    installation's ``ehsm_physics``, each with the first file that differs. A worker that runs a reference job after
    a co-simulation imports the physics its FMU brought, so stale FMUs would mix two versions in one document."""
    import zipfile

    import ehsm_physics

    here = Path(ehsm_physics.__file__).parent
    current = {f.name: f.read_bytes() for f in here.glob("*.py")}
    stale = []
    for name in sorted({Path(c).name for c in _needed(J)}):
        path = fmu_dir / name
        if not path.is_file():
            continue
        with zipfile.ZipFile(path) as zf:
            bundled = {Path(n).name: zf.read(n) for n in zf.namelist()
                       if n.startswith("resources/ehsm_physics/") and n.endswith(".py")}
        differs = sorted(n for n in set(bundled) | set(current) if bundled.get(n) != current.get(n))
        if differs:
            stale.append(f"{name} (ehsm_physics/{differs[0]})")
    return stale


def _needed(J: list[dict]) -> set[str]:
    from ehsm.scenario.reader import read_document

    needed = set()
    for job in J:
        if job["kind"] == "cosim":
            components = read_document(job["scenario"]).data["components"].values()
            needed |= {Path(c["fmu"]).name for c in components if "fmu" in c}
    return needed


def run(args) -> int:
    import json

    from ehsm.scenario.shipped import BUILD_HINT, fmu_dir_for

    work = work_path(args.work, args.out)
    fmu_dir = fmu_dir_for(args.fmu_dir, shipped=True)
    J = jobs(work, fmu_dir)
    if args.only:
        J = [j for j in J if any(fnmatch.fnmatchcase(j["key"], p) for p in args.only)]
        if not J:
            print(f"ehsm report: no job matches {', '.join(args.only)} (ehsm report --list shows the keys)",
                  file=sys.stderr)
            return 2
    if args.list:
        try:
            print(listing(J), flush=True)
        except BrokenPipeError:          # ehsm report --list | head
            pass
        return 0
    try:
        out = document_path(args.out, args.only)
    except ValueError as exc:
        print(f"ehsm report: {exc}", file=sys.stderr)
        return 2
    missing = missing_fmus(J, fmu_dir)
    if missing:
        print(f"ehsm report: {fmu_dir.resolve()} has no {', '.join(missing)}; {BUILD_HINT}", file=sys.stderr)
        return 2
    stale = stale_fmus(J, fmu_dir)
    if stale:
        print(f"ehsm report: the FMUs in {fmu_dir.resolve()} carry other physics than this ehsm_physics: "
              f"{', '.join(stale)} differ; rebuild them with `ehsm build` (the report would mix the two)",
              file=sys.stderr)
        return 2

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    _SIGNALLED.clear()
    old = {s: signal.signal(s, _raise_interrupted) for s in (signal.SIGINT, signal.SIGTERM)}
    t0 = time.perf_counter()
    n_done = 0
    try:
        work.mkdir(parents=True, exist_ok=True)
        hashes, sources = scenario_hashes(), source_digest()
        log(f"ehsm report: {len(J)} runs on {args.jobs} worker(s); outputs in {work}"
            + ("" if out else "; no document (--only without --out)"))
        R = execute(J, max(1, args.jobs), lambda m: log(m))
        n_done = len(R)
        failed = [k for k, r in R.items() if r["status"] not in ("completed", "stopped")]
        if out is not None:
            figdir = out.parent / "validation"
            figdir.mkdir(parents=True, exist_ok=True)
            tune_file = figdir / "tune_pdpi.json"
            tune = json.loads(tune_file.read_text()) if tune_file.is_file() else None
            log("ehsm report: writing the document and figures")
            conditions = f" with --jobs {args.jobs} on {os.cpu_count()} cores{_load()}" + (
                f"; a partial report, only the jobs matching {', '.join(args.only)}" if args.only else "")
            doc = build_document(R, figdir, hashes, tune, sha256(tune_file) if tune else None,
                                 time.perf_counter() - t0, conditions, sources, partial=bool(args.only))
            write_atomic(out, lambda tmp: tmp.write_text(doc))
            failed += getattr(build_document, "failures", [])
    except Interrupted as exc:
        # the command is ending: SIGINT and SIGTERM stay ignored until the process exits, so an impatient second
        # Ctrl-C cannot turn the clean exit 130 into a KeyboardInterrupt while the interpreter shuts down
        for s in old:
            signal.signal(s, signal.SIG_IGN)
        old = {}
        log(f"ehsm report: interrupted ({exc}) after {time.perf_counter() - t0:.0f} s; queued runs cancelled, "
            f"workers ended; {'no document written' if out is None else f'{out} left as it was'}")
        return 128 + exc.signum if exc.signum != signal.SIGINT else 130
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    log(f"ehsm report: {len(R)} runs in {time.perf_counter() - t0:.0f} s"
        + (f"; wrote {out} and {out.parent / 'validation'}/" if out is not None else "")
        + (f"; {len(failed)} failed: {', '.join(failed)}" if failed else ""))
    return 1 if failed else 0
