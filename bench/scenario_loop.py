"""The shipped default scenario's run, side by side with another tree (issue 34: the compiled call path's gain).

    .venv/bin/python bench/scenario_loop.py --baseline /work/base [--scenario default] [--repeats 5] [--update-doc]

Each round runs ``ehsm run <scenario>`` (``--no-page`` where the tree has it) three times, each in a fresh process
with its own tree's interpreter, FMUs (``<tree>/dist``, built by that tree's ``ehsm build``) and master: this tree,
this tree with ``EHSM_FMU_CALL_PATH=python`` (every FMU call through the FMUs' Python classes: what the compiled
call path saves), and the baseline tree (an older worktree with its own ``.venv`` and ``dist``). The figure is the
execution's wall time from the run's manifest.json (``wall_time_s``: from the start of the execution to its end, so
interpreter start-up, loading and the result files are outside it). Rounds alternate the three (the machine is
shared); medians and spreads (min - max) are printed with the machine's load, and whether this tree's results.csv
was byte for byte the same on both call paths in every round. ``--update-doc`` writes the table into
docs/performance.md.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- bench/scenario_loop.py: begin -->", "<!-- bench/scenario_loop.py: end -->"
TARGET_SPEEDUP = 2.0


def run_once(tree: Path, scenario: str, out: Path, python_path: bool = False) -> float:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "EHSM_FMU_CALL_PATH", "EHSM_FMU_DIR")}
    if python_path:
        env["EHSM_FMU_CALL_PATH"] = "python"
    ehsm = str(tree / ".venv" / "bin" / "ehsm")
    page = ["--no-page"] if "--no-page" in subprocess.run([ehsm, "run", "--help"], capture_output=True,
                                                          text=True).stdout else []   # an older tree has no page
    cmd = [ehsm, "run", f"scenarios/{scenario}.toml", "--out", str(out), "--fmu-dir", str(tree / "dist"), *page]
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=1800)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} (in {tree}) failed with exit {proc.returncode}:\n{proc.stderr[-2000:]}")
    return float(json.loads((out / "manifest.json").read_text())["wall_time_s"])


def measure(baseline: Path, scenario: str, repeats: int, log=print) -> dict:
    rows = {"this tree": [], "this tree, EHSM_FMU_CALL_PATH=python": [], f"baseline {baseline}": []}
    same: list[bool] = []
    with tempfile.TemporaryDirectory(prefix="ehsm-scenario-loop-") as tmp:
        for r in range(repeats):
            log(f"round {r + 1}/{repeats}", flush=True)
            rows["this tree"].append(run_once(ROOT, scenario, Path(tmp) / f"new{r}"))
            rows["this tree, EHSM_FMU_CALL_PATH=python"].append(run_once(ROOT, scenario, Path(tmp) / f"py{r}", True))
            rows[f"baseline {baseline}"].append(run_once(baseline, scenario, Path(tmp) / f"old{r}"))
            same.append((Path(tmp) / f"new{r}" / "results.csv").read_bytes()
                        == (Path(tmp) / f"py{r}" / "results.csv").read_bytes())
    commit = subprocess.run(["git", "-C", str(baseline), "log", "-1", "--format=%h"], capture_output=True,
                            text=True).stdout.strip()
    return {"scenario": scenario, "repeats": repeats, "baseline_commit": commit, "cpus": os.cpu_count(),
            "load_average": os.getloadavg()[0], "results_identical_on_both_call_paths": all(same),
            "rows": {k: {"median_s": statistics.median(v), "min_s": min(v), "max_s": max(v)} for k, v in rows.items()}}


def table(m: dict) -> str:
    rows = list(m["rows"].items())
    new = rows[0][1]["median_s"]
    lines = ["| run | execution wall time, s | baseline / this |", "|---|---|---|"]
    base = rows[-1][1]["median_s"]
    for name, x in rows:
        label = f"baseline (commit {m['baseline_commit']})" if name.startswith("baseline") else name
        lines.append(f"| {label} | {x['median_s']:.2f} ({x['min_s']:.2f} - {x['max_s']:.2f}) | "
                     f"{base / x['median_s']:.2f} |")
    speedup = base / new
    verdict = "met" if speedup >= TARGET_SPEEDUP else "NOT met"
    return (f"`ehsm run scenarios/{m['scenario']}.toml`, {m['repeats']} rounds, {m['cpus']} CPUs, load average "
            f"{m['load_average']:.1f}; median (min - max)\n\n" + "\n".join(lines) +
            f"\n\n- this tree {speedup:.2f} x faster than the baseline (target >= {TARGET_SPEEDUP:g}): {verdict}"
            f"\n- results.csv of this tree byte for byte the same on both call paths in every round: "
            f"{'yes' if m['results_identical_on_both_call_paths'] else 'NO'}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", type=Path, required=True, help="another worktree with its .venv and dist/")
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--update-doc", action="store_true")
    args = ap.parse_args(argv)
    for tree in (ROOT, args.baseline):
        if not (tree / ".venv" / "bin" / "ehsm").is_file() or not (tree / "dist").is_dir():
            raise SystemExit(f"{tree}: needs .venv/bin/ehsm and dist/ (python3 -m venv .venv && .venv/bin/pip "
                             f"install -e . && .venv/bin/ehsm build)")
    m = measure(args.baseline.resolve(), args.scenario, args.repeats,
                log=lambda *a, **k: print(*a, file=sys.stderr, **k))
    print(json.dumps(m, indent=1) if args.json else table(m))
    if args.update_doc:
        sys.path.insert(0, str(ROOT / "bench"))
        from doc_block import replace_block

        replace_block(DOC, BEGIN, END, f"{BEGIN}\n`.venv/bin/python bench/scenario_loop.py --baseline <worktree> "
                                       f"--update-doc`: {table(m)}\n{END}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
