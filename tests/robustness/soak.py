"""Soak runs in a fresh process, measured: resident memory (VmRSS) and open file descriptors.

``python soak.py cycles N [--keep-instances] FMU...``: N instantiate / setupExperiment / initialise / 10 doStep /
getReal / terminate / free cycles of every FMU through the master's :class:`ehsm.slaves.slave.FmuSlave` (extracted
once into the SHA-keyed cache); ``--keep-instances`` leaves out the free and keeps every instance alive, the leak
the soak is for, so a test can show it is caught. ``python soak.py loop SCENARIO STOP``: one closed-loop run of a
scenario to ``STOP`` seconds with memory sampled every 500 communication steps. Each prints one ``SOAK {json}`` line.

Memory is sampled after a warm-up (the first 5 % of the cycles, at least 3: kernels loaded from the cache, caches
filled), so the growth measured is what a long campaign would add; then every ``stride`` cycles (every cycle up to
200 cycles, about 100 samples beyond), which gives the median growth per cycle: a leak of every cycle shows in every
interval, while the allocator's occasional arena steps (about 2 MB, one interval each) do not move the median.
"""
from __future__ import annotations

import gc
import json
import os
import sys
import time


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def cycles(n: int, paths: list[str], keep_instances: bool = False) -> dict:
    import numpy as np

    from ehsm.slaves.slave import FmuSlave, read_model_info

    out = {}
    path0 = len(sys.path)
    kept = []
    for path in paths:
        info = read_model_info(path)
        outputs = info.outputs()
        buf = np.zeros(len(outputs))
        warm = max(3, n // 20)
        stride = max(1, (n - warm) // 100)
        samples = []
        t0 = time.perf_counter()
        bad = 0
        for k in range(n):
            s = FmuSlave(f"soak{k}", path, info)
            s.instantiate()
            s.setup_experiment(0.0, None, None)
            s.enter_initialization()
            s.exit_initialization()
            b = s.bind("Real", outputs, buf)
            for j in range(10):
                s.do_step(j * 1e-5, 1e-5)
            b.get()
            bad += int(not np.isfinite(buf).all())
            s.terminate()
            if keep_instances:
                kept.append(s)
            else:
                s.free()
            if k + 1 >= warm and (k + 1 - warm) % stride == 0:
                gc.collect()
                samples.append((k + 1, rss_mb(), fds()))
        w, end = samples[0], samples[-1]
        growth = [(b[1] - a[1]) / (b[0] - a[0]) for a, b in zip(samples, samples[1:])]
        out[info.name] = {"cycles": n, "warmup": warm, "rss_warm_mb": w[1], "rss_end_mb": end[1],
                          "rss_growth_mb_per_1000": (end[1] - w[1]) * 1000.0 / max(1, end[0] - w[0]),
                          "rss_median_growth_mb_per_cycle": float(np.median(growth)) if growth else 0.0,
                          "fds_warm": w[2], "fds_end": end[2], "non_finite": bad,
                          "seconds": time.perf_counter() - t0, "samples": samples,
                          "sys_path_growth": len(sys.path) - path0}
    return out


def loop(scenario: str, stop: float, out_dir: str) -> dict:
    from ehsm.execution.loop import Execution
    from ehsm.observers import Observer, Recorder
    from ehsm.scenario.system import load_system

    class Sampler(Observer):
        def __init__(self):
            self.samples = []

        def step_complete(self, tick, t):
            if tick % 500 == 0:
                self.samples.append((tick, t, rss_mb(), fds()))

    system = load_system(scenario, {"experiment.stop": stop})
    sampler = Sampler()
    rec = Recorder(system.recording.variables, system.recording.decimation)
    t0 = time.perf_counter()
    res = Execution(system, [rec, sampler]).run()
    s = sampler.samples
    first = s[len(s) // 5] if s else (0, 0.0, rss_mb(), fds())
    last = s[-1] if s else first
    return {"status": res.status, "reason": res.reason, "steps": res.steps, "stop": stop,
            "seconds": time.perf_counter() - t0, "rss_start_mb": first[2], "rss_end_mb": last[2],
            "rss_growth_mb": last[2] - first[2], "fds_start": first[3], "fds_end": last[3],
            "ticks_between": last[0] - first[0], "rows": rec.n}


def main(argv: list[str]) -> None:
    if argv[0] == "cycles":
        keep = "--keep-instances" in argv[2:]
        res = cycles(int(argv[1]), [a for a in argv[2:] if a != "--keep-instances"], keep_instances=keep)
    else:
        res = loop(argv[1], float(argv[2]), argv[3] if len(argv) > 3 else "")
    print("SOAK " + json.dumps(res), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
