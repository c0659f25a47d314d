"""Position controllers of the motor angle: PID (paper section 3) and series PD-PI (paper section 4).

Both read the set point and the measured motor angle and command the servo-valve current. Signals only: no
hydraulic port.

Error and feedback scaling (physics notes, section 1): e = K_fb (theta_ref - theta). K_fb = 1 is the paper's
literal reading (angle error in rad, current in mA); the paper's gains need a stated scaling for a stable loop,
chosen by the scenario work. Gains are in the paper's units (mA) and converted to A when packed.

Control laws, with the derivative filtered by N (x_f: filtered error, dx_f/dt = N (e - x_f)):
    PID:    i_u = Kp e + J + Kd N (e - x_f),                  dJ/dt = Ki e
    PD-PI:  w = K_pc e + K_dc N (e - x_f)   (the PD stage, C_PD(s) = K_pc + K_dc s / (1 + s/N))
            i_u = K_pi w + J,                                 dJ/dt = K_ii w
    i = clip(i_u, -i_max, i_max)     (rated current 10 mA, paper)
J is the integral term itself (in A), so a change of Ki during a run is bumpless. With K_pc = 1, K_dc = 0,
K_pi = Kp, K_ii = Ki the PD-PI performs the same floating-point operations as the PID and gives the same output
to the last bit.

Anti-windup: back-calculation (Astrom & Hagglund) with tracking gain K_aw = 1/T_t: while the output is saturated at
i_lim, dJ/dt gains the term K_aw (i_lim - i_u). K_aw = 0 switches anti-windup off. The default T_t = 10 ms (chosen)
is far below the integral time Kp/Ki = 4.2 s, so the integrator follows the limit within a few tens of ms.

Discrete-time behaviour: the inputs are held over a communication step, so e is constant and every signal is a
constant plus a multiple of exp(-N t); J and x_f are integrated over the step in closed form (exact for the held
input). The saturation status is sampled at the start of each step and held over it, as a sampled-data controller
does; a saturation that begins inside a step is acted on from the next step.
The outputs depend directly on both inputs: a master reads the command right after setting the angle.

With ``theta_interpolation = 1`` the measured angle runs linearly over the step from the previous step's input to
the latest, instead of being held at the latest (issue 35): a host that gives the controller the angle at the end
of each step (ehsm's ``inputs = "linear"``, which extrapolates it there because the command depends on it
directly) then gets J and x_f integrated over the error the step actually had, second order in the step, while the
command published at the end still uses the latest angle. Held, the derivative filter and the integral see the
end-of-step error over the whole step: a lead of H / 2, the first-order error left on a PD-PI axis. The set point
stays held (it jumps only at the breakpoints of its signal). The previous angle is part of the saved state; the
first step holds. A host that holds the outputs of the previous point (the angle of t over [t, t + H]) should keep
the default 0: interpolating from the angle of t - H there would add a step of lag.

Packed parameters:
    PID   : 0 K_fb, 1 Kp (A/rad), 2 Ki (A/(rad.s)), 3 Kd (A.s/rad), 4 N (1/s), 5 i_max (A), 6 K_aw (1/s)
    PD-PI : 0 K_fb, 1 K_pc, 2 K_dc (s), 3 K_pi (A/rad), 4 K_ii (A/(rad.s)), 5 N (1/s), 6 i_max (A), 7 K_aw (1/s)
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np
from numba import njit

from . import frame
from .component import Slot, Subsystem, Variable
from .params import Constraint, Param, ParameterSet, nonnegative, positive

MILLI = 1e-3
"""mA -> A: the gains are declared in the paper's mA units."""
PID_I_N, PDPI_I_N = 4, 5
"""Where N is in the packed parameters; i_max, K_aw and theta_interpolation follow it."""
PID_I_MAX, PDPI_I_MAX = PID_I_N + 1, PDPI_I_N + 1

_COMMON_HEAD = (
    positive("K_fb", 0.1, "1", "feedback scaling of the angle error, e = K_fb (theta_ref - theta)", "chosen",
             tunable=True, hi=1e6, note="the working loop (docs/validation.md); 1, the paper's literal reading, "
                                        "limit-cycles (fig14_pid_literal.toml); physics notes section 1"),
)
_COMMON_TAIL = (
    positive("N", 1000.0, "1/s", "derivative filter bandwidth", "chosen", tunable=True, hi=1e8,
             note="about 160 Hz: above the position loop, below the valve armature mode (740 Hz)"),
    positive("i_max", 0.01, "A", "output saturation (rated valve current)", "paper", tunable=True, hi=10.0),
    nonnegative("K_aw", 100.0, "1/s", "anti-windup back-calculation gain 1/T_t (0 = off)", "chosen", tunable=True,
                hi=1e8, note="T_t = 10 ms"),
    Param("theta_interpolation", 0.0, "1", "measured angle inside a step: 0 held at the latest input, 1 linear "
          "from the previous step's input to the latest", "chosen", lo=0.0, hi=1.0,
          note="1 with a host that gives the angle at the end of the step (ehsm's linear inputs)"),
)

PID_PARAMETERS = ParameterSet("PID", _COMMON_HEAD + (
    nonnegative("Kp", 21.0, "mA/rad", "proportional gain", "paper", tunable=True, hi=1e9),
    nonnegative("Ki", 5.0, "mA/(rad.s)", "integral gain", "paper", tunable=True, hi=1e9),
    nonnegative("Kd", 0.0, "mA.s/rad", "derivative gain", "paper", tunable=True, hi=1e9),
) + _COMMON_TAIL)

PDPI_PARAMETERS = ParameterSet("PDPI", _COMMON_HEAD + (
    nonnegative("K_pc", 0.829, "1", "PD stage proportional gain", "chosen", tunable=True, hi=1e9,
                note="the paper gives no PD-PI gains: tuned for the working loop by tools/tune_pdpi.py "
                     "(docs/validation/tune_pdpi.json); 1 with K_dc = 0, K_pi = Kp, K_ii = Ki reproduces the PID"),
    nonnegative("K_dc", 0.00161, "s", "PD stage derivative gain", "chosen", tunable=True, hi=1e9,
                note="tuned with K_pc and K_ii (tools/tune_pdpi.py)"),
    nonnegative("K_pi", 21.0, "mA/rad", "PI stage proportional gain", "chosen", tunable=True, hi=1e9,
                note="the paper's Kp"),
    nonnegative("K_ii", 18.4, "mA/(rad.s)", "PI stage integral gain", "chosen", tunable=True, hi=1e9,
                note="tuned with K_pc and K_dc (tools/tune_pdpi.py)"),
) + _COMMON_TAIL)


# --- closed-form step update -------------------------------------------------------------------------------------
@njit(cache=True)
def _phi(z):
    """(1 - exp(-z)) / z, = 1 at z = 0, accurate for small z."""
    if z == 0.0:
        return 1.0
    return -math.expm1(-z) / z


@njit(cache=True)
def _convolved_decay(a, b, H):
    """Integral over [0, H] of exp(-a (H - t)) exp(-b t) dt, for a, b >= 0, without overflow."""
    z = a - b
    if z >= 0.0:
        return math.exp(-b * H) * H * _phi(z * H)
    return math.exp(-a * H) * H * _phi(-z * H)


@njit(cache=True)
def controller_output(P, Q, J, i_max):
    """Unsaturated and saturated command from the terms i_u = P + Q + J."""
    i_u = P + Q + J
    i = i_u
    if i > i_max:
        i = i_max
    elif i < -i_max:
        i = -i_max
    return i_u, i


@njit(cache=True)
def _saturation(i_u, i_max):
    """(saturated, the limit it is held at) of the unsaturated command i_u against +-i_max."""
    if i_u > i_max:
        return True, i_max
    if i_u < -i_max:
        return True, -i_max
    return False, 0.0


@njit(cache=True)
def controller_advance(P, Q, R, S, J, x_f, e, N, K_aw, i_max, H, x_new):
    """Exact update over a step with e held. The signals over the step are

        i_u(t) = P + Q exp(-N t) + J(t),    dJ/dt = R + S exp(-N t) [+ K_aw (i_lim - i_u(t)) if saturated]

    (saturation sampled at the step start). x_new = [J(H), x_f(H)].
    """
    i_u = P + Q + J
    saturated, lim = _saturation(i_u, i_max)
    if saturated:
        # dJ/dt = alpha + beta exp(-N t) - K_aw J
        alpha = R + K_aw * (lim - P)
        beta = S - K_aw * Q
        J1 = J * math.exp(-K_aw * H) + alpha * H * _phi(K_aw * H) + beta * _convolved_decay(K_aw, N, H)
    else:
        J1 = J + R * H + S * H * _phi(N * H)
    x_new[0] = J1
    x_new[1] = e + (x_f - e) * math.exp(-N * H)


@njit(cache=True)
def _psi(z):
    """(z - 1 + exp(-z)) / z^2 = integral over [0, 1] of u exp(-z (1 - u)) du, = 1/2 at z = 0."""
    if z < 1e-3:
        return 0.5 - z / 6.0 + z * z / 24.0
    return (z + math.expm1(-z)) / (z * z)


@njit(cache=True)
def controller_advance_linear(a, b, c, d, J, x_f, e0, e1, N, K_aw, i_max, H, x_new):
    """Exact update over a step with e linear from e0 to e1, for terms P = a e, Q = b (e - x_f), R = c e,
    S = d (e - x_f) (:func:`pid_terms`, :func:`pdpi_terms`). With g = (e1 - e0) / H the signals over the step are

        e - x_f = g / N + D0 exp(-N t),  D0 = e0 - x_f(0) - g / N,
        i_u = a (e0 + g t) + b (g / N + D0 exp(-N t)) + J,   dJ/dt = c (e0 + g t) + d (g / N + D0 exp(-N t))
        [+ K_aw (i_lim - i_u) if saturated, sampled at the step start],

    x_new = [J(H), x_f(H)]. With e1 = e0 the same values as :func:`controller_advance`."""
    g = (e1 - e0) / H
    D0 = e0 - x_f - g / N
    i_u = a * e0 + b * (e0 - x_f) + J
    saturated, lim = _saturation(i_u, i_max)
    if saturated:
        # dJ/dt = alpha + beta t + gamma exp(-N t) - K_aw J
        alpha = c * e0 + d * g / N + K_aw * (lim - a * e0 - b * g / N)
        beta = (c - K_aw * a) * g
        gamma = (d - K_aw * b) * D0
        J1 = (J * math.exp(-K_aw * H) + alpha * H * _phi(K_aw * H) + beta * H * H * _psi(K_aw * H)
              + gamma * _convolved_decay(K_aw, N, H))
    else:
        J1 = J + c * (e0 * H + 0.5 * g * H * H) + d * (g * H / N + D0 * H * _phi(N * H))
    x_new[0] = J1
    x_new[1] = e1 - g / N + (x_f - e0 + g / N) * math.exp(-N * H)


@njit(cache=True)
def pid_terms(e, x_f, prm):
    """(P, Q, R, S) of the PID: i_u = P + Q exp(-N t) + J, dJ/dt = R + S exp(-N t)."""
    return prm[1] * e, prm[3] * prm[4] * (e - x_f), prm[2] * e, 0.0


@njit(cache=True)
def pdpi_terms(e, x_f, prm):
    """(P, Q, R, S) of the series PD-PI, from the PD stage output w = w_c + w_d exp(-N t)."""
    w_c = prm[1] * e
    w_d = prm[2] * prm[5] * (e - x_f)
    return prm[3] * w_c, prm[3] * w_d, prm[4] * w_c, prm[4] * w_d


# --- the compiled step on the frame (ehsm_physics.frame) -----------------------------------------------------------
@njit(cache=True)
def _controller_outputs(u, x, p, y, pdpi):
    """``compute_outputs`` of the PID (``pdpi`` False) or the PD-PI on the frame's arrays."""
    e = p[0] * (u[0] - u[1])
    if pdpi:
        P, Q, _, _ = pdpi_terms(e, x[1], p)
        i_u, i = controller_output(P, Q, x[0], p[PDPI_I_MAX])
    else:
        P, Q, _, _ = pid_terms(e, x[1], p)
        i_u, i = controller_output(P, Q, x[0], p[PID_I_MAX])
    y[0] = i
    y[1] = e
    y[2] = i_u


@njit(cache=True)
def _controller_frame_step(t, H, f, i, pdpi):
    """``Subsystem.step`` of the PID or the PD-PI on its frame (``_PositionController._advance``, then the outputs)."""
    if not frame.legal_step(t, H):
        return frame.STEP_REFUSED
    _, u, y, x, p, _, extra, _, _, _, _ = frame.views(f, i)
    frame.save(f, i)
    k = PDPI_I_N if pdpi else PID_I_N        # N, i_max, K_aw, theta_interpolation follow
    if H != 0.0:
        e = p[0] * (u[0] - u[1])
        if p[k + 3] == 1.0:
            e0 = p[0] * (u[0] - extra[1]) if extra[0] != 0.0 else e
            if pdpi:
                a, _, c, _ = pdpi_terms(1.0, 1.0, p)
                _, b, _, d = pdpi_terms(0.0, -1.0, p)
            else:
                a, _, c, _ = pid_terms(1.0, 1.0, p)
                _, b, _, d = pid_terms(0.0, -1.0, p)
            controller_advance_linear(a, b, c, d, x[0], x[1], e0, e, p[k], p[k + 2], p[k + 1], H, x)
            extra[0], extra[1] = 1.0, u[1]
        else:
            if pdpi:
                P, Q, R, S = pdpi_terms(e, x[1], p)
            else:
                P, Q, R, S = pid_terms(e, x[1], p)
            controller_advance(P, Q, R, S, x[0], x[1], e, p[k], p[k + 2], p[k + 1], H, x)
    f[0] = t + H
    _controller_outputs(u, x, p, y, pdpi)
    return frame.finish(f, i, y)


@njit(cache=True)
def pid_frame_step(t, H, f, i):
    return _controller_frame_step(t, H, f, i, False)


@njit(cache=True)
def pdpi_frame_step(t, H, f, i):
    return _controller_frame_step(t, H, f, i, True)


@njit(cache=True)
def _controller_frame_outputs(f, i, pdpi):
    """The outputs after inputs or parameters were set (``update_outputs``); the dirty flag cleared when they are
    finite (else left set, for the Python path to say why)."""
    _, u, y, x, p, _, _, _, _, _, _ = frame.views(f, i)
    _controller_outputs(u, x, p, y, pdpi)
    if frame.first_nonfinite(y) >= 0:
        return frame.STEP_FAILED
    i[frame.H_DIRTY] = 0
    return frame.STEP_OK


@njit(cache=True)
def pid_frame_outputs(f, i):
    return _controller_frame_outputs(f, i, False)


@njit(cache=True)
def pdpi_frame_outputs(f, i):
    return _controller_frame_outputs(f, i, True)


class _PositionController(Subsystem):
    """Common part of the PID and the PD-PI: inputs, outputs, states, closed-form stepping."""

    inputs = (
        Variable("theta_ref", "rad", "motor angle set point"),
        Variable("theta", "rad", "measured motor angle"),
    )
    outputs = (
        Variable("i", "A", "valve current command (saturated)"),
        Variable("error", "rad", "scaled angle error e = K_fb (theta_ref - theta)"),
        Variable("i_unsat", "A", "command before saturation"),
    )
    states = (
        Variable("J", "A", "integral term"),
        Variable("x_f", "rad", "derivative filter state (filtered error)"),
    )
    dependencies = {name: ("theta_ref", "theta") for name in ("i", "error", "i_unsat")}
    constraints = (Constraint("theta_interpolation * (1 - theta_interpolation) <= 0",
                              "theta_interpolation is 0 (held angle) or 1 (linear angle)"),)
    _have_prev = Slot()
    _theta_prev = Slot()
    """The angle input of the previous step and whether there was one: state with theta_interpolation = 1."""

    @classmethod
    def slot_layout(cls):
        return (("_have_prev", 1), ("_theta_prev", 1))
    _i_N: int
    _i_max: int
    _i_aw: int

    @staticmethod
    def terms(e, x_f, prm):  # pragma: no cover - replaced by a compiled function
        raise NotImplementedError

    def error(self) -> float:
        return self.p[0] * (self.u[0] - self.u[1])

    def compute_outputs(self) -> None:
        e = self.error()
        P, Q, _, _ = self.terms(e, self.x[1], self.p)
        i_u, i = controller_output(P, Q, self.x[0], self.p[self._i_max])
        self.y[0] = i
        self.y[1] = e
        self.y[2] = i_u

    def _advance(self, t: float, H: float) -> None:
        if H == 0.0:
            return
        e = self.error()
        if self.values["theta_interpolation"] == 1.0:
            e0 = self.p[0] * (self.u[0] - self._theta_prev) if self._have_prev else e
            a, _, c, _ = self.terms(1.0, 1.0, self.p)
            _, b, _, d = self.terms(0.0, -1.0, self.p)
            controller_advance_linear(a, b, c, d, self.x[0], self.x[1], e0, e, self.p[self._i_N],
                                      self.p[self._i_aw], self.p[self._i_max], H, self.x)
            self._theta_prev, self._have_prev = float(self.u[1]), 1.0
            return
        P, Q, R, S = self.terms(e, self.x[1], self.p)
        controller_advance(P, Q, R, S, self.x[0], self.x[1], e, self.p[self._i_N], self.p[self._i_aw],
                           self.p[self._i_max], H, self.x)

    def extra_state(self) -> list[float]:
        return [self._have_prev, self._theta_prev]

    def set_extra_state(self, extra: list[float]) -> None:
        if len(extra) != 2:
            super().set_extra_state(extra)
        self._have_prev, self._theta_prev = float(extra[0]), float(extra[1])


class PID(_PositionController):
    """PID position controller with filtered derivative, saturation and back-calculation anti-windup."""

    name = "PID"
    parameters = PID_PARAMETERS
    terms = staticmethod(pid_terms)
    frame_step = staticmethod(pid_frame_step)
    frame_outputs = staticmethod(pid_frame_outputs)
    _i_N, _i_max, _i_aw = PID_I_N, PID_I_MAX, PID_I_N + 2

    def pack(self, values: Mapping[str, float]) -> np.ndarray:
        return np.array([values["K_fb"], values["Kp"] * MILLI, values["Ki"] * MILLI, values["Kd"] * MILLI,
                         values["N"], values["i_max"], values["K_aw"], values["theta_interpolation"]],
                        dtype=np.float64)


class PDPI(_PositionController):
    """Series PD-PI position controller, C(s) = (K_pc + K_dc s/(1 + s/N)) (K_pi + K_ii/s), same limits."""

    name = "PDPI"
    parameters = PDPI_PARAMETERS
    terms = staticmethod(pdpi_terms)
    frame_step = staticmethod(pdpi_frame_step)
    frame_outputs = staticmethod(pdpi_frame_outputs)
    _i_N, _i_max, _i_aw = PDPI_I_N, PDPI_I_MAX, PDPI_I_N + 2

    def pack(self, values: Mapping[str, float]) -> np.ndarray:
        return np.array([values["K_fb"], values["K_pc"], values["K_dc"], values["K_pi"] * MILLI,
                         values["K_ii"] * MILLI, values["N"], values["i_max"], values["K_aw"],
                         values["theta_interpolation"]], dtype=np.float64)
