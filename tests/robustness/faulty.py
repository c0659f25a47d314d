"""A small pythonfmu FMU that fails on purpose at a chosen time (test only).

``Faulty``: input ``u``, outputs ``y = t`` and ``u_seen``; parameters ``fail_at`` (s) and ``mode``. From the first
``doStep`` starting at ``t >= fail_at`` it

- mode 0: refuses the step (fmi2Discard, message logged with status Error);
- mode 1: raises an exception (pythonfmu turns it into fmi2Fatal);
- mode 2: returns OK with ``y`` = NaN (an FMU breaking the "no NaN after OK" rule);
- mode 3: hangs (loops in Python, forever).
"""
from __future__ import annotations

import textwrap
import uuid
from pathlib import Path

SOURCE = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class {cls}(Fmi2Slave):
    """y = t until t >= fail_at, then fails as selected by mode (0 discard, 1 exception, 2 NaN, 3 hang)."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.u = 0.0
        self.y = 0.0
        self.u_seen = 0.0
        self.fail_at = 1e30
        self.mode = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("u_seen", causality=Fmi2Causality.output))
        self.register_variable(Real("fail_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("mode", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        for u in root.find("ModelStructure").find("Outputs"):
            u.set("dependencies", "")
        return root

    def do_step(self, t, dt):
        if t >= self.fail_at - 1e-12:
            mode = int(self.mode)
            if mode == 0:
                self.log(f"failure injected at t = {{t:.6g}} s", Fmi2Status.error)
                return False
            if mode == 1:
                raise RuntimeError(f"exception injected at t = {{t:.6g}} s")
            if mode == 2:
                self.y = float("nan")
                return True
            while True:
                pass
        self.y = t + dt
        self.u_seen = self.u
        return True
'''


def build_faulty(dest: Path) -> Path:
    from pythonfmu.builder import FmuBuilder

    cls = f"Faulty_{uuid.uuid4().hex[:10]}"
    script = Path(dest) / f"{cls}.py"
    script.write_text(textwrap.dedent(SOURCE).format(cls=cls))
    path = Path(FmuBuilder.build_FMU(script, dest=dest, canGetAndSetFMUstate=True, canSerializeFMUstate=True))
    return path.rename(path.with_name("Faulty.fmu"))
