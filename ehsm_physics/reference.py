"""Monolithic reference model: the whole EHSM in one ODE system, solved with tight tolerances.

It is the ground truth that measures co-simulation error. It assembles the *same* compiled kernels the subsystems
use, but replaces every TLM line by the lumped volume it stands for (the limit T -> 0 of the co-simulation):

    HPS node        (V_hps / B) dp_s/dt = Q_pump - Q_relief - Q_P           (or p_s held constant)
    EHSV            armature, spool, pilot chambers (eqs 1-18 corrected), supply p_s, return p_T = 0
    lines A, B      eqs 30-31 corrected (defect 11), lumped volumes V_A, V_B
    motor           nine chambers, port plate, shaft (eqs 19-29 corrected)
    controller      PID or series PD-PI in continuous time (the co-simulation samples it at the step), or an
                    open-loop current

State layout (``X_*``): EHSV [theta, omega, x, v, P1, P2, P3], lines [p_A, p_B], chambers [9], shaft
[theta_m, omega_m], HPS [p_s, y_rv], controller [J, x_f]. Inputs ``u`` = [open-loop current (A), angle set point
(rad), load torque (N.m)].

:func:`ReferenceModel.simulate_scipy` (Radau, rtol 1e-8, piecewise between the input jumps) is the ground truth;
:func:`ReferenceModel.simulate` solves the same right-hand side with the project's compiled SDIRK2 and serves as
an independent cross-check (the two agree to about 1e-8 relative in angle, a test checks it). Measured here on a
30 ms open-loop run: Radau 1.6 s (27,000 right-hand-side calls), SDIRK2 restarted every 0.1 ms 6.8 s.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
from numba import njit

from . import controllers as ctl
from . import integrator
from . import motor as mot
from . import servo_valve as sv
from . import supply as hps
from .component import StepError
from .lines import line_pressure_rates, volume_pressure_rate
from .params import ParameterError

# --- state layout --------------------------------------------------------------------------------------------------
X_EHSV = 0
X_PA, X_PB = 7, 8
X_PC = 9
X_THETA, X_OMEGA = 18, 19
X_PS, X_YRV = 20, 21
X_J, X_XF = 22, 23
N_STATES = 24

U_I, U_REF, U_TLOAD = 0, 1, 2

# --- packed parameter layout: the subsystems' own packed arrays one after the other, then the model's own ---------
O_EHSV = 0
O_MOT = O_EHSV + sv.N_PACK
O_HPS = O_MOT + mot.N_PACKED
O_CTL = O_HPS + hps.N_PACKED
N_CTL = 9
"""The longest controller packing (the PD-PI: its eight gains and limits, then theta_interpolation)."""
O_OWN = O_CTL + N_CTL
R_VA, R_VB, R_CTRL, R_SUPPLY, R_PS = range(O_OWN, O_OWN + 5)
N_PARAMS = O_OWN + 5

CTRL_OPEN, CTRL_PID, CTRL_PDPI = 0, 1, 2
SUPPLY_HPS, SUPPLY_CONSTANT = 0, 1
CONTROLLERS = {"open": CTRL_OPEN, "PID": CTRL_PID, "PDPI": CTRL_PDPI}
SUPPLIES = {"hps": SUPPLY_HPS, "constant": SUPPLY_CONSTANT}


@njit(cache=True)
def _controller(x, u, p, dxdt):
    """Command current (A); writes dJ/dt and dx_f/dt. Continuous form of controllers.py."""
    kind = int(p[R_CTRL])
    if kind == CTRL_OPEN:
        dxdt[X_J] = 0.0
        dxdt[X_XF] = 0.0
        return u[U_I]
    prm = p[O_CTL:O_CTL + N_CTL]
    e = prm[0] * (u[U_REF] - x[X_THETA])
    if kind == CTRL_PID:
        P, Q, R, S = ctl.pid_terms(e, x[X_XF], prm)
        N, i_max, K_aw = prm[4], prm[5], prm[6]
    else:
        P, Q, R, S = ctl.pdpi_terms(e, x[X_XF], prm)
        N, i_max, K_aw = prm[5], prm[6], prm[7]
    i_u, i = ctl.controller_output(P, Q, x[X_J], i_max)
    dJ = R + S
    if i != i_u:
        dJ += K_aw * (i - i_u)
    dxdt[X_J] = dJ
    dxdt[X_XF] = N * (e - x[X_XF])
    return i


@njit(cache=True)
def reference_rhs(t, x, u, p, dxdt):
    """Right-hand side of the monolithic model (integrator contract)."""
    i = _controller(x, u, p, dxdt)
    supply_constant = int(p[R_SUPPLY]) == SUPPLY_CONSTANT
    p_s = p[R_PS] if supply_constant else x[X_PS]
    p_T = 0.0
    p_ehsv = p[O_EHSV:O_MOT]
    p_mot = p[O_MOT:O_HPS]
    p_hps = p[O_HPS:O_CTL]
    # servo valve: pilot stage and spool see the supply node and the tank
    sv.ehsv_rhs_core(x[X_EHSV:X_EHSV + 7], i, p_s, p_T, p_ehsv, dxdt[X_EHSV:X_EHSV + 7])
    Q_A, Q_B, Q_Pm, _ = sv.main_stage_flows(x[X_EHSV + sv.S_X], p_s, p_T, x[X_PA], x[X_PB], p_ehsv)
    Q1, Q2, _, _, _ = sv.pilot_flows(x[X_EHSV:X_EHSV + 7], p_s, p_T, p_ehsv)
    # motor between the two lumped lines
    out = np.empty(mot.N_CORE)
    mot.motor_core(x[X_THETA], x[X_OMEGA], x[X_PC:X_PC + mot.Z], x[X_PA], x[X_PB], u[U_TLOAD], p_mot,
                   dxdt[X_PC:X_PC + mot.Z], out)
    dxdt[X_THETA] = x[X_OMEGA]
    dxdt[X_OMEGA] = out[mot.C_DOMEGA]
    dA, dB = line_pressure_rates(p_mot[mot.P_B], p[R_VA], p[R_VB], x[X_PA], x[X_PB], Q_A, out[mot.C_QIN],
                                 out[mot.C_QDR], Q_B)
    dxdt[X_PA] = dA
    dxdt[X_PB] = dB
    # supply node
    if supply_constant:
        dxdt[X_PS] = 0.0
        dxdt[X_YRV] = 0.0
    else:
        f = np.empty(3)
        hps.hps_flows(x[X_PS], x[X_YRV], p_hps, f)
        q_net = f[0] - f[1] - (Q_Pm + Q1 + Q2)
        dxdt[X_PS] = volume_pressure_rate(p_hps[hps.I_B], p_hps[hps.I_V], x[X_PS], q_net)
        dxdt[X_YRV] = f[2]


@njit(cache=True)
def command_current(x, u, p):
    """The valve current (A) the controller commands in state x."""
    scratch = np.empty(N_STATES)
    return _controller(x, u, p, scratch)


@dataclass
class Trajectory:
    """Sampled solution: time (s) and the named signals (SI)."""

    t: np.ndarray
    signals: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


class ReferenceModel:
    """The closed-loop (or open-loop) EHSM as one ODE system.

    ``controller``: "PID", "PDPI" or "open"; ``supply``: "hps" (the HPS node with its volume, pump and relief
    valve) or "constant" (p_s held at ``p_supply``). Parameter overrides go by subsystem, each validated by that
    subsystem's own declaration.
    """

    def __init__(self, controller: str = "PID", supply: str = "constant", p_supply: float = 200e5,
                 ehsv: Mapping[str, float] | None = None, motor: Mapping[str, float] | None = None,
                 hps_params: Mapping[str, float] | None = None, controller_params: Mapping[str, float] | None = None):
        if controller not in CONTROLLERS:
            raise ParameterError(f"reference: controller {controller!r} not in {sorted(CONTROLLERS)}")
        if supply not in SUPPLIES:
            raise ParameterError(f"reference: supply {supply!r} not in {sorted(SUPPLIES)}")
        if not (np.isfinite(p_supply) and p_supply > 0.0):
            raise ParameterError(f"reference: p_supply = {p_supply!r}: outside the allowed range (0, inf) Pa")
        self.valve = sv.ServoValve(**dict(ehsv or {}))
        self.motor = mot.BentAxisMotor(**dict(motor or {}))
        self.supply = hps.HydraulicPowerSupply(**dict(hps_params or {}))
        ctrl_cls = ctl.PDPI if controller == "PDPI" else ctl.PID
        self.controller_model = ctrl_cls(**dict(controller_params or {}))
        self.controller = controller
        p = np.zeros(N_PARAMS)
        p[O_EHSV:O_MOT] = self.valve.p
        p[O_MOT:O_HPS] = self.motor.p
        p[O_HPS:O_CTL] = self.supply.p
        p[O_CTL:O_CTL + self.controller_model.p.size] = self.controller_model.p
        p[R_VA] = self.motor.values["V_A"]
        p[R_VB] = self.motor.values["V_B"]
        p[R_CTRL] = CONTROLLERS[controller]
        p[R_SUPPLY] = SUPPLIES[supply]
        p[R_PS] = p_supply
        self.p = p
        self.atol = np.concatenate([
            np.array([v.atol for v in self.valve.states]),
            np.full(2, 1.0),
            np.array([v.atol for v in self.motor.states[:mot.Z + 2]]),   # chambers and shaft (no step means)
            np.array([1.0, 1.0]),
            np.array([1e-9, 1e-9]),
        ])

    def initial_state(self) -> np.ndarray:
        """Every subsystem's own initial state at its initial boundary, as the FMUs start in a co-simulation: the
        lines at the motor's initial chamber pressure, the supply charged (constant) or not (HPS), the servo valve
        at its null state for that supply and those lines."""
        x = np.zeros(N_STATES)
        mx = self.motor.initial_state()
        x[X_PC:X_PC + mot.Z] = mx[:mot.Z]
        x[X_THETA] = mx[mot.S_THETA]
        x[X_OMEGA] = mx[mot.S_OMEGA]
        p_lines = self.motor.values["p_c0"]
        x[X_PA] = x[X_PB] = p_lines
        x[X_PS] = self.p[R_PS] if self.p[R_SUPPLY] == SUPPLY_CONSTANT else 0.0   # the HPS starts uncharged
        x[X_YRV] = self.supply.initial_state()[0]
        P_n, P_3 = sv.pilot_null_pressures(x[X_PS], 0.0, self.valve.p)
        x[X_EHSV + sv.S_P1] = x[X_EHSV + sv.S_P2] = P_n
        x[X_EHSV + sv.S_P3] = P_3
        return x

    def simulate(self, t_end: float, dt_out: float, inputs: Callable[[float], tuple[float, float, float]],
                 rtol: float = 1e-8, x0: np.ndarray | None = None) -> Trajectory:
        """Integrate from 0 to t_end with the compiled SDIRK2; inputs(t) -> (i_open, theta_ref, T_load) is
        sampled at the start of each output interval and held over it (so events should fall on the grid)."""
        n = int(round(t_end / dt_out))
        x = self.initial_state() if x0 is None else np.array(x0, dtype=np.float64)
        hw = np.zeros(1)
        stats = np.zeros(4, dtype=np.int64)
        X = np.empty((n + 1, N_STATES))
        I = np.empty(n + 1)
        U = np.empty((n + 1, 3))
        X[0] = x
        U[0] = inputs(0.0)
        I[0] = command_current(x, U[0], self.p)
        for k in range(n):
            u = np.asarray(inputs(k * dt_out), dtype=np.float64)
            code = integrator.advance_sdirk2(reference_rhs, x, k * dt_out, dt_out, u, self.p, self.atol, rtol, hw,
                                             stats)
            if code != integrator.OK:
                raise StepError(f"reference: step from t = {k * dt_out:g} s failed: "
                                f"{integrator.FAILURE_TEXT.get(code, code)}")
            X[k + 1] = x
            U[k + 1] = inputs((k + 1) * dt_out)
            I[k + 1] = command_current(x, U[k + 1], self.p)
        self.stats = stats
        return self._trajectory(np.arange(n + 1) * dt_out, X, I)

    def simulate_scipy(self, t_end: float, dt_out: float, inputs: Callable[[float], tuple[float, float, float]],
                       method: str = "Radau", rtol: float = 1e-8, atol_scale: float = 1e-2,
                       breakpoints: tuple[float, ...] = ()) -> Trajectory:
        """The same model solved by ``scipy.integrate.solve_ivp`` (one call per interval between breakpoints,
        the times where the inputs jump), sampled every dt_out. Default: Radau at rtol 1e-8, the ground truth."""
        from scipy.integrate import solve_ivp

        p = self.p
        dx = np.empty(N_STATES)
        n = int(round(t_end / dt_out))
        t_out = np.arange(n + 1) * dt_out
        edges = [0.0] + sorted(b for b in breakpoints if 0.0 < b < t_end) + [t_out[-1]]
        x = self.initial_state()
        X = np.empty((n + 1, N_STATES))
        X[0] = x
        nfev = 0
        for a, b in zip(edges[:-1], edges[1:]):
            u = np.asarray(inputs(0.5 * (a + b)), dtype=np.float64)

            def f(t, y):
                reference_rhs(t, np.ascontiguousarray(y), u, p, dx)
                return dx.copy()

            mask = (t_out > a) & (t_out <= b)
            with np.errstate(over="ignore"):   # scipy's difference Jacobian probes far beyond the stiff scales
                sol = solve_ivp(f, (a, b), x, method=method, t_eval=t_out[mask], rtol=rtol,
                                atol=self.atol * atol_scale)
            if not sol.success:
                raise StepError(f"reference (solve_ivp {method}) on [{a:g}, {b:g}] s: {sol.message}")
            X[mask] = sol.y.T
            x = sol.y[:, -1].copy()
            nfev += sol.nfev
        I = np.array([command_current(np.ascontiguousarray(xk), np.asarray(inputs(tk), dtype=np.float64), p)
                      for tk, xk in zip(t_out, X)])
        self.scipy_nfev = nfev
        return self._trajectory(t_out, X, I)

    def _trajectory(self, t: np.ndarray, X: np.ndarray, I: np.ndarray) -> Trajectory:
        s = {
            "theta": X[:, X_THETA], "omega": X[:, X_OMEGA], "i": I,
            "x_spool": X[:, X_EHSV + sv.S_X], "theta_armature": X[:, X_EHSV + sv.S_THETA],
            "P1": X[:, X_EHSV + sv.S_P1], "P2": X[:, X_EHSV + sv.S_P2], "P3": X[:, X_EHSV + sv.S_P3],
            "p_A": X[:, X_PA], "p_B": X[:, X_PB], "p_s": X[:, X_PS], "J": X[:, X_J],
            "p_chamber_min": X[:, X_PC:X_PC + mot.Z].min(axis=1),
        }
        return Trajectory(t, s)
