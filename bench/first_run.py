"""What README.md's first command costs: ``ehsm build`` from an empty cache, then ``ehsm run scenarios/default.toml
--plot --progress`` on the FMUs it built, each in a fresh process (wall clock, spawn to exit), and the run's
real-time factor (simulated time / the manifest's ``wall_time_s``, the stepping alone).

    .venv/bin/python bench/first_run.py [--json]
    .venv/bin/python bench/first_run.py --update-doc      # rewrite the generated sentence of README.md
    .venv/bin/python bench/first_run.py --from SAVED.json --update-doc      # the same from a --json output

The cache (``$EHSM_CACHE_DIR``: the numba kernels, the compiled FMU binary, the extracted FMUs) and the FMUs go to a
temporary folder, so the build compiles everything as on a fresh machine; pip's own time is not measured.
tests/scenarios/test_user_docs.py checks that the sentence is of the default scenario as it is now (step, stop time,
components) and that a short run's real-time factor is within a factor 10 of the one quoted.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from ehsm.scenario.reader import read_document

from doc_block import replace_block

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "default.toml"
DOC = ROOT / "README.md"
BEGIN, END = "<!-- bench/first_run.py: begin -->", "<!-- bench/first_run.py: end -->"


def _timed(args: list[str], env: dict, log) -> float:
    log("$ ehsm " + " ".join(args))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "ehsm.commands.cli", *args], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=3600)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"ehsm {' '.join(args)} failed (exit {proc.returncode}): {proc.stderr.strip()[-2000:]}")
    return wall


def measure(work: Path, log=print) -> dict:
    env = dict(os.environ, EHSM_CACHE_DIR=str(work / "cache"))
    build = _timed(["build", "--out", str(work / "dist")], env, log)
    run = _timed(["run", str(SCENARIO.relative_to(ROOT)), "--out", str(work / "run"), "--plot", "--progress",
                  "--fmu-dir", str(work / "dist")], env, log)
    manifest = json.loads((work / "run" / "manifest.json").read_text())
    exp = read_document(SCENARIO).data
    sim = exp["experiment"]["stop"] - exp["experiment"].get("start", 0.0)
    return {"build_s": build, "run_s": run, "stepping_s": manifest["wall_time_s"], "steps": manifest["steps"],
            "simulated_s": sim, "step": exp["experiment"]["step"], "components": len(exp["components"]),
            "real_time_factor": sim / manifest["wall_time_s"], "cpus": os.cpu_count(),
            "load_average": os.getloadavg()[0], "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}


def sentence(m: dict) -> str:
    """The generated block of README.md."""
    text = (f"How long the command takes besides pip (measured by `bench/first_run.py --update-doc`, {m['date']}, "
            f"{m['cpus']} CPUs, load average {m['load_average']:.1f}): `ehsm build` {m['build_s'] / 60:.1f} min "
            f"from an empty cache, then `ehsm run` {m['run_s']:.0f} s, of which {m['stepping_s']:.0f} s stepping "
            f"the {m['simulated_s']:g} s of the default scenario ({m['components']} components, {m['steps']} steps "
            f"of {m['step']:g} s): {m['real_time_factor']:.2g} x real time, a simulated second costs about "
            f"{1 / m['real_time_factor']:.1f} s; the rest loads the FMUs, checks the accuracy (the run again at "
            "half the step) and draws the plots. The build's compilation is paid once per machine; a later "
            "`ehsm build` or `ehsm run` loads what it stored.")
    return "\n".join([BEGIN, *textwrap.wrap(text, 118, break_on_hyphens=False), END])


def update_doc(m: dict) -> None:
    replace_block(DOC, BEGIN, END, sentence(m))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--update-doc", action="store_true", help="rewrite the generated sentence of README.md")
    parser.add_argument("--from", dest="from_json", metavar="JSON", help="take the figures from a --json output")
    args = parser.parse_args(argv)
    if args.from_json:
        m = json.loads(Path(args.from_json).read_text())
    else:
        with tempfile.TemporaryDirectory(prefix="ehsm_first_run_") as work:
            m = measure(Path(work), lambda text: print(text, file=sys.stderr, flush=True))
    if args.update_doc:
        update_doc(m)
    print(json.dumps(m, indent=1) if args.json else " ".join(sentence(m).splitlines()[1:-1]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
