"""Sweep throughput with 1 and 2 Dask worker processes on the same sweep (prints runs/s and the ratio).

The sweep: 12 variants of a CPU-bound mock-slave scenario (a first-order lag coupled to an integrator,
60 000 communication steps, about 1.5 s per run on an idle core). Each cluster is started and its workers
have imported the master before the clock starts, so the figure is the steady throughput, not the start-up.
Each measurement writes into a fresh folder (nothing is skipped by resume). The load average before and
after, and the cores actually busy with runs (CPU time of the runs / wall time) are printed, since a shared
machine changes the figures: two workers can only double the throughput when two cores are free.

    .venv/bin/python bench/sweep_throughput.py [--runs 12] [--stop 60]
"""
from __future__ import annotations

import argparse
import logging
import os
import tempfile
import textwrap
import time
from pathlib import Path

SCENARIO = """
title = "benchmark: first-order lag coupled to an integrator"
connections = ["lag.y -> acc.u"]
[experiment]
stop = {stop}
step = 0.001
algorithm = "gauss-seidel"
[components.lag]
model = "ehsm.slaves.mock:linear"
options = {{ A = [[-10.0]], B = [[10.0]], C = [[1.0]], x0 = [0.0], inputs = ["u"], outputs = ["y"] }}
[components.acc]
model = "ehsm.slaves.mock:linear"
options = {{ A = [[0.0]], B = [[1.0]], C = [[1.0]], x0 = [0.0], inputs = ["u"], outputs = ["z"] }}
[[inputs]]
signal = "step"
time = 0.05
after = 1.0
to = "lag.u"
[recording]
variables = ["lag.y", "acc.z"]
decimation = 100
[sweep]
[[sweep.factors]]
input = "lag.u"
field = "after"
name = "u"
range = [0.5, 2.0]
num = {runs}
[[sweep.metrics]]
name = "y_ss"
kind = "steady"
variable = "lag.y"
"""


def _warm():
    import ehsm.slaves.mock  # noqa: F401
    import ehsm.runner  # noqa: F401
    import ehsm.sweep.worker  # noqa: F401
    return os.getpid()


def measure(path: Path, workers: int, out: Path) -> tuple[float, int, float]:
    from distributed import Client, LocalCluster

    from ehsm.sweep import run_sweep

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        client.run(_warm)
        t0 = time.perf_counter()
        res = run_sweep(path, out, client=client, plots=False)
        dt = time.perf_counter() - t0
    assert res.ok and len(res.ran) == len(res.rows), res.counts()
    return dt, len(res.ran), sum(r["cpu_time_s"] for r in res.rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--stop", type=float, default=60.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="ehsm-sweep-bench-") as tmp:
        tmp = Path(tmp)
        path = tmp / "bench.toml"
        path.write_text(textwrap.dedent(SCENARIO.format(stop=args.stop, runs=args.runs)))
        load0 = os.getloadavg()
        print(f"cores {os.cpu_count()}, load average before (1/5/15 min): "
              + " ".join(f"{x:.2f}" for x in load0))
        rates = {}
        for n in (1, 2):
            dt, runs, cpu = measure(path, n, tmp / f"out{n}")
            rates[n] = runs / dt
            print(f"{n} worker{'s' if n > 1 else ' '}: {runs} runs in {dt:6.2f} s = {rates[n]:.3f} runs/s; "
                  f"CPU {cpu / runs:.2f} s per run, {cpu / dt:.2f} cores busy with runs")
        print(f"throughput ratio 2 workers / 1 worker: {rates[2] / rates[1]:.2f} (target >= 1.6)")
        print("load average after (1/5/15 min): " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
