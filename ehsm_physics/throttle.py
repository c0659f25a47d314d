"""Throttle: a variable orifice between two TLM nodes, Q-type at ports A (inlet side) and B.

Used for the paper's HPS test (figure 2: the supply loaded by a throttle of area A_th to tank) and the motor test
(figure 9). The area is an input so that a scenario can step it.

Equations (resolved form of paper eqs 19-20, physics notes defect 8; fluid.py): with q the flow A -> B and the
port pressures p_A = c_A - Zc_A q, p_B = c_B + Zc_B q (tlm.py),
    q = K sgn(dp) sqrt(|dp|) regularised near dp = 0,   dp = p_A - p_B,   K = Cd A_th sqrt(2 / rho),
solved by :func:`ehsm_physics.fluid.tlm_orifice_flow` (Hopsan's closed form q = K (sqrt(dc + Z^2 K^2 / 4) - Z K / 2)
for the unregularised law). The throttle is a round hole: its laminar transition is at D_h = sqrt(4 A_th / pi).
Cavitation needs no clamp here: p_A and p_B always lie between c_B and c_A, so the throttle never drives a port
below the lower of the two incoming waves.

Packed parameters: 0 Cd, 1 rho, 2 nu, 3 Re_cr, 4 A_p0, 5 B_p0 (the rest pressures, which the compiled step reads).
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np
from numba import njit

from . import frame
from .component import Subsystem, Variable
from .fluid import FLUID_PARAMETERS, round_hydraulic_diameter, tlm_orifice_flow, transition_pressure_dh
from .params import ParameterSet
from .tlm import Port, StartsAtRest, q_rest_inputs, rest_pressure

I_CD, I_RHO, I_NU, I_RECR, I_REST = 0, 1, 2, 3, 4
N_PORTS = 2

THROTTLE_PARAMETERS = ParameterSet("Throttle", tuple(p for p in FLUID_PARAMETERS if p.name != "B")
                                   + (rest_pressure("A_p0", "A"), rest_pressure("B_p0", "B")))
"""The fluid parameters an orifice uses (the bulk modulus plays no part in a volume-free orifice) and the rest
pressures of its two ports."""


@njit(cache=True)
def throttle_flow(area, c_a, z_a, c_b, z_b, prm):
    """Flow A -> B (m3/s) through a throttle of area ``area`` (m2) between TLM nodes (c_a, z_a) and (c_b, z_b)."""
    if area <= 0.0:
        return 0.0
    cd, rho = prm[I_CD], prm[I_RHO]
    K = cd * area * math.sqrt(2.0 / rho)
    dp_t = transition_pressure_dh(cd, round_hydraulic_diameter(area), rho, prm[I_NU], prm[I_RECR])
    return tlm_orifice_flow(K, c_a, z_a, c_b, z_b, dp_t)


@njit(cache=True)
def throttle_ports(u, prm, y):
    """Outputs [A_q, A_p, B_q, B_p, q] from inputs [A_th, A_c, A_Zc, B_c, B_Zc]."""
    q = throttle_flow(u[0], u[1], u[2], u[3], u[4], prm)
    y[0] = -q
    y[1] = u[1] - u[2] * q
    y[2] = q
    y[3] = u[3] + u[4] * q
    y[4] = q


@njit(cache=True)
def throttle_frame_step(t, H, f, i):
    """``Throttle.step`` on its frame (:mod:`ehsm_physics.frame`): the count of steps of tlm.StartsAtRest, then the
    outputs from the inputs held over the step (the lines at rest over the first), bit for bit the Python step."""
    if not frame.legal_step(t, H):
        return frame.STEP_REFUSED
    _, u, y, _, p, _, extra, _, _, _, _ = frame.views(f, i)
    frame.save(f, i)
    extra[STEPS_SLOT] = min(extra[STEPS_SLOT] + 1.0, 2.0)
    f[0] = t + H
    held = q_rest_inputs(u, 1, p[I_REST:I_REST + N_PORTS]) if extra[STEPS_SLOT] == 1.0 else u
    throttle_ports(held, p, y)
    return frame.finish(f, i, y)


class Throttle(StartsAtRest, Subsystem):
    """Orifice of variable area between two C-type nodes; no states. Like every Q-type port it publishes at the
    end of a step, from the inputs held over it (tlm.py), so its outputs lag its inputs by one step; before its
    first step, those of lines at rest (tlm.StartsAtRest)."""

    name = "Throttle"
    parameters = THROTTLE_PARAMETERS
    inputs = (
        Variable("A_th", "m2", "throttle opening area", lo=0.0),
        Variable("A_c", "Pa", "TLM wave variable of the node at port A"),
        Variable("A_Zc", "Pa.s/m3", "TLM characteristic impedance at port A", lo=0.0),
        Variable("B_c", "Pa", "TLM wave variable of the node at port B"),
        Variable("B_Zc", "Pa.s/m3", "TLM characteristic impedance at port B", lo=0.0),
    )
    outputs = (
        Variable("A_q", "m3/s", "flow from the throttle into the node at port A (= -q)"),
        Variable("A_p", "Pa", "pressure at port A, c_A + Zc_A A_q"),
        Variable("B_q", "m3/s", "flow from the throttle into the node at port B (= q)"),
        Variable("B_p", "Pa", "pressure at port B, c_B + Zc_B B_q"),
        Variable("q", "m3/s", "flow through the throttle from A to B"),
    )

    ports = (Port("A", "Q", "upstream side of the orifice", rest="A_p0"),
             Port("B", "Q", "downstream side of the orifice", rest="B_p0"))
    frame_step = staticmethod(throttle_frame_step)

    def pack(self, values: Mapping[str, float]) -> np.ndarray:
        return np.array([values["Cd"], values["rho"], values["nu"], values["Re_cr"], values["A_p0"], values["B_p0"]],
                        dtype=np.float64)

    def compute_outputs(self) -> None:
        if self._steps == 0:
            self.y[4] = 0.0
            self._rest_port_outputs()
            return
        throttle_ports(self.step_inputs(), self.p, self.y)


STEPS_SLOT = Throttle.slots()[0]["_steps"][0]
"""Where tlm.StartsAtRest's count of steps is in the frame's slots (read by :func:`throttle_frame_step`)."""
