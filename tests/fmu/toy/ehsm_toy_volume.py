"""A small Subsystem for testing the FMU plumbing: a leaky hydraulic volume fed by a flow.

    (V / B) dp/dt = q_in - p / R          (one stiff-enough linear state with an exact solution)
    p_meas = p                            (state only)
    q_net  = gain q_in - p / R            (direct feedthrough of q_in)

For constant q_in the exact solution is p(t) = p_inf + (p0 - p_inf) exp(-t / tau), p_inf = R q_in, tau = V R / B.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ehsm_physics.component import Subsystem, Variable
from ehsm_physics.params import ParameterError, ParameterSet, nonnegative, positive


@njit(cache=True)
def _rhs(t, x, u, p, dxdt):
    dxdt[0] = p[0] * (u[0] - x[0] / p[1])


class ToyVolume(Subsystem):
    """Leaky volume used to test ehsm_fmi on its own."""

    name = "ToyVolume"
    parameters = ParameterSet("ToyVolume", [
        positive("V", 1e-5, "m3", "volume", "chosen"),
        positive("B", 1.5e9, "Pa", "bulk modulus", "chosen"),
        positive("R", 1e11, "Pa.s/m3", "leakage resistance", "chosen"),
        nonnegative("p0", 0.0, "Pa", "initial pressure", "chosen"),
        positive("T_line", 1e-5, "s", "line delay", "chosen"),
        positive("gain", 1.0, "1", "feedthrough gain on q_in", "chosen", tunable=True),
    ])
    inputs = (Variable("q_in", "m3/s", "flow into the volume", 0.0, lo=-1e-3, hi=1e-3),)
    outputs = (Variable("p_meas", "Pa", "volume pressure"),
               Variable("q_net", "m3/s", "net flow into the volume"))
    states = (Variable("p", "Pa", "volume pressure", 0.0, atol=1.0),)
    dependencies = {"q_net": ("q_in",)}
    rhs = staticmethod(_rhs)

    def pack(self, values):
        return np.array([values["B"] / values["V"], values["R"], values["gain"]])

    def check_parameters(self, values):
        if values["p0"] > 1e9:
            raise ParameterError(f"ToyVolume: p0 = {values['p0']:g} Pa above 1e9 Pa")

    def initial_state(self):
        return np.array([self.values["p0"]])

    def compute_outputs(self):
        self.y[0] = self.x[0]
        self.y[1] = self.p[2] * self.u[0] - self.x[0] / self.p[1]
