"""Start-up cost: what a new process pays before its first step (prints a table, or one JSON object).

Every figure is measured in a fresh Python process, from its spawn to the end of the first step (wall clock):

- ``cold_start_s``: the master runs 1 ms of ``scenarios/default.toml`` (eight FMUs; ``ehsm.execution.loop.Execution``,
  what ``ehsm run`` does without writing results) with an empty ``$EHSM_CACHE_DIR``: FMUs extracted and every
  kernel compiled in the process;
- ``warm_start_s``: the same with the cache that run filled;
- ``host_first_step_s``: one FMU of ``dist/`` extracted, instantiated, initialised and stepped once at its default
  step by a host in a fresh process, with the filled cache: fmpy (``FMU2Slave``) and libcosim (libcosimpy,
  ``CosimExecution.step``);
- ``import_s``: the import of the physics package and its subsystem modules (timed inside the process).

Each figure is repeated (``--repeat``; cold runs ``--cold-repeat``, host runs ``--host-repeat``) and reported as median,
min and max; the machine is shared, so compare figures of one run only. Needs the FMUs built (``ehsm build``).

    .venv/bin/python bench/startup.py [--json] [--repeat N] [--cold-repeat N] [--host-repeat N] [--fmu-dir DIR]
    .venv/bin/python bench/startup.py --update-doc [--before OLD.json]   # rewrite the table in docs/performance.md
    .venv/bin/python bench/startup.py --from NEW.json --update-doc --before OLD.json    # the same from saved runs

The master runs the FMUs the scenario names (``dist/``); ``--fmu-dir`` sets where the hosts take theirs.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ehsm_fmi.catalog import fmu_names
from doc_block import replace_block

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "default.toml"
FMUS = fmu_names()

MASTER = """
import json, sys, time
from ehsm.execution.loop import Execution
from ehsm.observers import Observer
from ehsm.scenario.system import load_system

class FirstStep(Observer):
    first = None
    def step_complete(self, tick, t):
        if self.first is None:
            self.first = time.time()

system = load_system(sys.argv[1], {"experiment.stop": 1e-3})
obs = FirstStep()
result = Execution(system, [obs]).run()
assert result.status == "completed", result.reason
print("RESULT " + json.dumps({"first_step": obs.first}))
"""

FMPY = """
import json, sys, time
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
md = read_model_description(path)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="bench")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
fmu.doStep(0.0, float(md.defaultExperiment.stepSize))
first = time.time()
fmu.terminate()
fmu.freeInstance()
print("RESULT " + json.dumps({"first_step": first}))
"""

LIBCOSIM = """
import json, sys, time
from fmpy import read_model_description
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimSlave import CosimLocalSlave
path = sys.argv[1]
h = float(read_model_description(path).defaultExperiment.stepSize)
ex = CosimExecution.from_step_size(step_size=int(round(h * 1e9)))
ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name="bench"))
assert ex.step(), "libcosim step failed"
first = time.time()
print("RESULT " + json.dumps({"first_step": first}))
"""

IMPORT = """
import json, time
t0 = time.perf_counter()
import ehsm_physics, ehsm_physics.supply, ehsm_physics.servo_valve, ehsm_physics.motor, ehsm_physics.controllers
import ehsm_physics.throttle
print("RESULT " + json.dumps({"import_s": time.perf_counter() - t0}))
"""


def _child(code: str, args, cache: Path, source_on_path: bool) -> dict:
    """Run ``code`` in a fresh interpreter; its RESULT line, plus ``spawn_to_first_step_s``."""
    env = dict(os.environ, EHSM_CACHE_DIR=str(cache))
    env.pop("PYTHONPATH", None)
    if source_on_path:
        env["PYTHONPATH"] = str(ROOT)
    with tempfile.TemporaryDirectory(prefix="ehsm_startup_") as cwd:
        t_spawn = time.time()
        proc = subprocess.run([sys.executable, "-c", code, *map(str, args)], cwd=cwd, env=env,
                              capture_output=True, text=True, timeout=1800)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"child failed (exit {proc.returncode}): {proc.stderr.strip()[-2000:]}")
    out = json.loads(lines[-1][7:])
    if "first_step" in out:
        out["spawn_to_first_step_s"] = out["first_step"] - t_spawn
    return out


def _summary(values: list[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "runs": values}


def measure(repeat: int, cold_repeat: int, fmu_dir: Path, work: Path, log=print,
            host_repeat: int | None = None) -> dict:
    missing = [n for n in FMUS if not (fmu_dir / f"{n}.fmu").exists()]
    if missing:
        raise SystemExit(f"bench/startup.py: {', '.join(missing)} not in {fmu_dir}: run `ehsm build` first")
    cold, warm = [], []
    cache = work / "cache-0"
    for k in range(cold_repeat):
        cache = work / f"cache-{k}"
        log(f"cold start {k + 1}/{cold_repeat} (empty cache {cache}: compiles every kernel) ...")
        cold.append(_child(MASTER, [SCENARIO], cache, True)["spawn_to_first_step_s"])
    for k in range(repeat):
        log(f"warm start {k + 1}/{repeat} ...")
        warm.append(_child(MASTER, [SCENARIO], cache, True)["spawn_to_first_step_s"])
    hosts = {}
    for host, code in (("fmpy", FMPY), ("libcosim", LIBCOSIM)):
        hosts[host] = {}
        for name in FMUS:
            log(f"{host}: first step of {name} ...")
            runs = [_child(code, [fmu_dir / f"{name}.fmu"], cache, False)["spawn_to_first_step_s"]
                    for _ in range(host_repeat or repeat)]
            hosts[host][name] = _summary(runs)
    imports = [_child(IMPORT, [], cache, True)["import_s"] for _ in range(repeat)]
    return {"cold_start_s": _summary(cold), "warm_start_s": _summary(warm), "host_first_step_s": hosts,
            "import_s": _summary(imports), "repeat": repeat, "cold_repeat": cold_repeat,
            "load_average": os.getloadavg(), "cpus": os.cpu_count()}


DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- bench/startup.py: begin -->", "<!-- bench/startup.py: end -->"


def _label() -> str:
    try:
        rev = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                             text=True, timeout=30).stdout.strip()
    except OSError:
        rev = ""
    return rev or "unknown revision"


def _cell(s: dict | None) -> str:
    if s is None:
        return ""
    return f"{s['median']:.2f} ({s['min']:.2f}-{s['max']:.2f}, n = {len(s['runs'])})"


def doc_table(now: dict, before: dict | None = None) -> str:
    """The generated block of docs/performance.md: every figure of ``now`` (and of ``before``, side by side)."""
    rows = [("`cold_start_s`", "cold_start_s", None), ("`warm_start_s`", "warm_start_s", None)]
    rows += [(f"`host_first_step_s` {host} {name}", "host_first_step_s", (host, name))
             for host, names in now["host_first_step_s"].items() for name in names]
    rows += [("`import_s`", "import_s", None)]

    def get(data, key, sub):
        if data is None:
            return None
        value = data.get(key)
        if sub is not None and value is not None:
            value = value.get(sub[0], {}).get(sub[1])
        return value

    head = "| figure, s: median (min-max, runs) |" + (f" before ({before['label']}) |" if before else "") + \
        f" now ({now['label']}) |"
    lines = [BEGIN, "",
             f"Generated by `bench/startup.py --update-doc` on {now['date']}, load average "
             f"{now['load_average'][0]:.1f} on {now['cpus']} CPUs at the end (the machine shared with other work "
             f"during the runs)" + (f"; the before column by the same script on {before['date']}, load average "
                                     f"{before['load_average'][0]:.1f}" if before else "") + ".", "",
             head, "|---|" + ("---|" if before else "") + "---|"]
    for title, key, sub in rows:
        lines.append(f"| {title} |" + (f" {_cell(get(before, key, sub))} |" if before else "") +
                     f" {_cell(get(now, key, sub))} |")
    lines += ["", END]
    return "\n".join(lines)


def update_doc(now: dict, before: dict | None) -> None:
    replace_block(DOC, BEGIN, END, doc_table(now, before))


def _fmt(s: dict) -> str:
    return f"{s['median']:7.2f} s  (min {s['min']:.2f}, max {s['max']:.2f}, n = {len(s['runs'])})"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each warm figure (default 3)")
    parser.add_argument("--cold-repeat", type=int, default=1, help="cold runs, each with a new empty cache (1)")
    parser.add_argument("--host-repeat", type=int, default=None, help="runs of each host figure (default --repeat)")
    parser.add_argument("--update-doc", action="store_true", help="rewrite the generated table of "
                                                                  "docs/performance.md with these figures")
    parser.add_argument("--before", metavar="JSON", help="with --update-doc: a --json output of an earlier "
                                                         "revision, shown side by side")
    parser.add_argument("--from", dest="from_json", metavar="JSON",
                        help="take the figures from a saved --json or --save output instead of measuring")
    parser.add_argument("--label", help="name of the revision measured (default: git describe)")
    parser.add_argument("--save", metavar="JSON", help="also write the figures to this file")
    parser.add_argument("--fmu-dir", default=str(ROOT / "dist"), help="the FMUs (default dist/)")
    args = parser.parse_args(argv)

    def log(text):
        print(text, file=sys.stderr, flush=True)

    if args.from_json:
        out = json.loads(Path(args.from_json).read_text())
    else:
        with tempfile.TemporaryDirectory(prefix="ehsm_startup_cache_") as work:
            out = measure(args.repeat, args.cold_repeat, Path(args.fmu_dir), Path(work), log, args.host_repeat)
        out["label"] = args.label or _label()
        out["date"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    if args.save:
        Path(args.save).write_text(json.dumps(out, indent=1) + "\n")
    if args.update_doc:
        update_doc(out, json.loads(Path(args.before).read_text()) if args.before else None)
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    print(f"cold_start_s          {_fmt(out['cold_start_s'])}")
    print(f"warm_start_s          {_fmt(out['warm_start_s'])}")
    for host, rows in out["host_first_step_s"].items():
        for name, s in rows.items():
            print(f"host_first_step_s  {host:8s} {name:13s} {_fmt(s)}")
    print(f"import_s              {_fmt(out['import_s'])}")
    print(f"load average {', '.join(f'{x:.1f}' for x in out['load_average'])} on {out['cpus']} CPUs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
