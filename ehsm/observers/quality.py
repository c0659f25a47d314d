"""Coupling quality: power and energy across declared bonds, and the step-halving comparison of two runs.

A bond is an effort/flow pair on each side of a connection (hydraulic: pressure x flow; mechanical: torque x
speed; the master does not care which). Side a's power ``P_a = sign_a e_a f_a`` is what a delivers into the
bond, side b's ``P_b = sign_b e_b f_b`` what b receives; a perfect coupling gives P_a = P_b. Energies are the
trapezoidal integrals over the communication points. The residual E_a - E_b is the energy the coupling created
(or destroyed); relative to the energy exchanged it is a scheme-independent measure of the coupling error.
"""
from __future__ import annotations

import numpy as np

from . import Observer


class BondMonitor(Observer):
    def __init__(self, bonds):
        self.bonds = list(bonds)

    def start(self, execution):
        ex = execution.exchange
        idx = lambda refs: np.array([ex.index[str(r)][1] for r in refs], np.intp)
        B = self.bonds
        self.Y = ex.Y["Real"]
        self.ea, self.fa = idx([b.a.effort for b in B]), idx([b.a.flow for b in B])
        self.eb, self.fb = idx([b.b.effort for b in B]), idx([b.b.flow for b in B])
        self.sa = np.array([b.a.sign for b in B])
        self.sb = np.array([b.b.sign for b in B])
        n = len(B)
        self.Ea, self.Eb, self.Eres_abs = np.zeros(n), np.zeros(n), np.zeros(n)
        self.Pmax, self.Presmax = np.zeros(n), np.zeros(n)
        self.Pa, self.Pb = self._power()
        self.t = execution.timebase.time(0)

    def _power(self):
        Y = self.Y
        return self.sa * Y[self.ea] * Y[self.fa], self.sb * Y[self.eb] * Y[self.fb]

    def step_complete(self, tick, t):
        pa, pb = self._power()
        h = t - self.t
        self.Ea += 0.5 * h * (pa + self.Pa)
        self.Eb += 0.5 * h * (pb + self.Pb)
        r = np.abs(pa - pb)
        self.Eres_abs += 0.5 * h * (r + np.abs(self.Pa - self.Pb))
        np.maximum(self.Presmax, r, out=self.Presmax)
        np.maximum(self.Pmax, np.maximum(np.abs(pa), np.abs(pb)), out=self.Pmax)
        self.Pa, self.Pb, self.t = pa, pb, t

    def report(self) -> list[dict]:
        out = []
        for k, b in enumerate(self.bonds):
            exchanged = max(abs(self.Ea[k]), abs(self.Eb[k]))
            out.append({
                "name": b.name, "kind": b.kind,
                "side_a": {"effort": str(b.a.effort), "flow": str(b.a.flow), "energy_J": float(self.Ea[k])},
                "side_b": {"effort": str(b.b.effort), "flow": str(b.b.flow), "energy_J": float(self.Eb[k])},
                "energy_residual_J": float(self.Ea[k] - self.Eb[k]),
                "relative_energy_residual": float(abs(self.Ea[k] - self.Eb[k]) / exchanged) if exchanged > 0
                else 0.0,
                "integral_abs_power_residual_J": float(self.Eres_abs[k]),
                "max_power_W": float(self.Pmax[k]),
                "max_power_residual_W": float(self.Presmax[k]),
            })
        return out


def compare_runs(coarse, fine, order: int = 1) -> dict:
    """Step-halving estimate: recorded outputs of a run at H against a run at H/2 on the common time points.
    With a scheme of order p the error of the H run is about ``|y_H - y_H/2| 2^p / (2^p - 1)``."""
    tc, tf = coarse.column("time"), fine.column("time")
    out = {"order_assumed": order, "variables": {}}
    common = np.intersect1d(np.round(tc, 12), np.round(tf, 12))
    ic = np.searchsorted(np.round(tc, 12), common)
    jf = np.searchsorted(np.round(tf, 12), common)
    fac = 2 ** order / (2 ** order - 1)
    for name in coarse.variables:
        if name not in fine.variables:
            continue
        a, b = coarse.column(name)[ic], fine.column(name)[jf]
        diff = float(np.max(np.abs(a - b))) if len(a) else 0.0
        span = float(np.max(np.abs(b))) if len(b) else 0.0
        out["variables"][name] = {"max_abs_difference": diff, "estimated_error": diff * fac,
                                  "estimated_relative_error": diff * fac / span if span > 0 else 0.0}
    out["points_compared"] = int(len(common))
    return out
