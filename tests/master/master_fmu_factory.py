"""Build tiny FMUs with pythonfmu directly, independently of the project's FMU code (test only).

Each script gets a unique module name (pythonfmu FMUs share one interpreter and sys.modules).
"""
from __future__ import annotations

import textwrap
import uuid
from pathlib import Path

HEADER = """
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real, Integer
from pythonfmu.enums import Fmi2Status
"""

INTEGRATOR = """
class {cls}(Fmi2Slave):
    '''dx/dt = k u, y = x (no direct feedthrough: ModelStructure says dependencies="").'''
    def __init__(self, **kw):
        super().__init__(**kw)
        self.u = 0.0
        self.x = {x0}
        self.k = 1.0
        self.steps = 0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output, getter=lambda: self.x))
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Integer("steps", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete))

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        for u in root.find("ModelStructure").find("Outputs"):
            u.set("dependencies", "")
        return root

    def do_step(self, t, dt):
        self.x += self.k * self.u * dt
        self.steps += 1
        return True
"""

GAIN = """
class {cls}(Fmi2Slave):
    '''y = a u + b, computed in do_step (direct feedthrough: no dependencies attribute).'''
    def __init__(self, **kw):
        super().__init__(**kw)
        self.u = 0.0
        self.y = 0.0
        self.a = 1.0
        self.b = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("a", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("b", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))

    def do_step(self, t, dt):
        self.y = self.a * self.u + self.b
        return True
"""

FAILING = """
class {cls}(Fmi2Slave):
    '''y = t; refuses (fmi2Discard with a log message) every step starting at t >= 0.5.'''
    def __init__(self, **kw):
        super().__init__(**kw)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, t, dt):
        if t >= 0.5 - 1e-12:
            self.log(f"cannot go on at t = {{t:.3f}}", Fmi2Status.error)
            return False
        self.y = t + dt
        return True
"""


def build(kind: str, dest: Path, **fmt) -> Path:
    from pythonfmu.builder import FmuBuilder

    cls = f"{kind.capitalize()}_{uuid.uuid4().hex[:10]}"
    src = {"integrator": INTEGRATOR, "gain": GAIN, "failing": FAILING}[kind]
    script = dest / f"{cls}.py"
    script.write_text(HEADER + textwrap.dedent(src).format(cls=cls, **fmt))
    return Path(FmuBuilder.build_FMU(script, dest=dest, canGetAndSetFMUstate=True, canSerializeFMUstate=True))
