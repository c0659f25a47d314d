"""Per-step master overhead on slaves that do nothing (no-op set/get/do_step): what the master itself costs.

Run: ``.venv/bin/python tests/master/bench_overhead.py [N_SLAVES]`` (not collected by pytest; no timing
assertions anywhere). Each slave has two inputs and two outputs, connected in a ring.
"""
from __future__ import annotations

import pathlib
import sys
import tempfile
import time

from ehsm.execution.loop import Execution
from ehsm.observers import Recorder
from ehsm.slaves.slave import Binding, ModelInfo, Slave, VariableInfo
from ehsm.scenario.system import load_system


class Null(Slave):
    def __init__(self, name, n_in=2, n_out=2):
        self.name = name
        v = {f"u{i}": VariableInfo(f"u{i}", i, "Real", "input", "continuous") for i in range(n_in)}
        v.update({f"y{i}": VariableInfo(f"y{i}", n_in + i, "Real", "output", "continuous") for i in range(n_out)})
        self.info = ModelInfo("Null", "null", v, {f"y{i}": () for i in range(n_out)}, True, False, True)

    def instantiate(self): pass
    def setup_experiment(self, *a): pass
    def enter_initialization(self): pass
    def exit_initialization(self): pass
    def do_step(self, t, h): pass
    def terminate(self): pass
    def free(self): pass

    def bind(self, vtype, names, buf):
        f = lambda: None  # noqa: E731
        return Binding(f, f, tuple(names), buf)


def main(n: int = 4) -> None:
    comps = "".join(f'[components.c{i}]\nmodel = "null"\n' for i in range(n))
    conns = ", ".join(f'"c{i}.y0 -> c{(i + 1) % n}.u0", "c{i}.y1 -> c{(i + 1) % n}.u1"' for i in range(n))
    p = pathlib.Path(tempfile.mkdtemp()) / "s.toml"
    for alg in ("jacobi", "gauss-seidel", "iterative"):
        p.write_text(f'connections = [{conns}]\n[experiment]\nstop = 1.0\nstep = 1e-5\nalgorithm = "{alg}"\n{comps}')
        system = load_system(p, models={"null": Null})
        for dec in (None, 10):
            obs = [Recorder(system.recording.variables, dec)] if dec else []
            ex = Execution(system, obs)
            t0 = time.perf_counter()
            r = ex.run()
            w = time.perf_counter() - t0
            print(f"{alg:13s} {n} slaves, recorder {'every 10th step' if dec else 'off':15s}: "
                  f"{w / r.steps * 1e6:6.2f} us/step")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4)
