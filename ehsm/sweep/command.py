"""``ehsm sweep SCENARIO [--workers N] [--scheduler ADDRESS] [--out DIR]``: run the scenario's ``[sweep]``.

Exit status: 0 every variant completed (or ended by a stop condition), 1 some variants failed (the table
and their errors are written) or the sweep could not run, 2 the scenario or its ``[sweep]`` is invalid,
130 interrupted (the finished runs are kept; the same command resumes).
"""
from __future__ import annotations

import sys


def add_arguments(parser) -> None:
    parser.add_argument("scenario", help="scenario file (TOML) with a [sweep] section, see scenarios/README.md")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes of the embedded Dask cluster (default: the CPU count)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="use the Dask scheduler at ADDRESS (e.g. tcp://host:8786) instead of a local cluster")
    parser.add_argument("--out", metavar="DIR", help="output folder (default results/<sweep name>_sweep)")
    parser.add_argument("--retry-failed", action="store_true", help="rerun the variants that failed before")
    parser.add_argument("--no-plots", action="store_true", help="do not draw the PNG plots")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from ..errors import EhsmError, ScenarioError
    from .execute import run_sweep

    if args.workers is not None and args.workers < 1:
        print(f"ehsm sweep: --workers must be at least 1, got {args.workers}", file=sys.stderr)
        return 2
    if args.workers is not None and args.scheduler:
        print("ehsm sweep: --workers applies to the local cluster; the scheduler's workers are used with "
              "--scheduler", file=sys.stderr)
        return 2
    try:
        res = run_sweep(args.scenario, args.out, workers=args.workers, scheduler=args.scheduler,
                        progress=not args.no_progress, retry_failed=args.retry_failed, plots=not args.no_plots)
    except ScenarioError as exc:
        print(f"ehsm sweep: invalid scenario\n{exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nehsm sweep: interrupted; the finished runs are kept, the same command resumes", file=sys.stderr)
        return 130
    except (EhsmError, OSError) as exc:
        print(f"ehsm sweep: {exc}", file=sys.stderr)
        return 1
    counts = ", ".join(f"{n} {s}" for s, n in sorted(res.counts().items()))
    stream = sys.stdout if res.ok else sys.stderr
    print(f"{len(res.rows)} variants: {counts} (ran {len(res.ran)}, skipped {len(res.skipped)} already done)",
          file=stream)
    if res.spec.fork_at is not None:
        print(f"forked at sweep.fork_at = {res.spec.fork_at:g} s: the shared prefix and its checkpoint are in "
              f"{res.out_dir / 'fork'}", file=stream)
    for r in res.rows:
        if r["status"] not in ("completed", "stopped"):
            print(f"  {r['run_id']} {r['status']}: {r['error'] or r['reason']}", file=sys.stderr)
    print(f"table in {res.files['csv']}" + (f" and {res.files['parquet']}" if "parquet" in res.files else ""),
          file=stream)
    return 0 if res.ok else 1
