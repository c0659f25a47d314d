"""The runs of ``ehsm report``: the list of jobs (co-simulations of the shipped scenarios with their overrides, and
reference solutions) and the entry point a worker process runs for one job."""
from __future__ import annotations

import time
from pathlib import Path

from .paper import (DT_OUT, FIG17_I, FIG17_PS, FLOW_DROPS, FLOW_STOP, HALVING_STEPS, KFB_GRID, LAND_ECCENTRICITIES,
                    LAND_EDGE_RADII, P_C0, P_C0_RATIO, PID_GAINS, SCEN, T_STEP_CL, T_STEP_OL, fig17_stop, flow_key,
                    land_key, pdpi_gains, reference_model)


def step_overrides(path: Path, H: float) -> dict:
    """Overrides for communication step H: the step and the decimation that keeps the recorded interval at DT_OUT
    (the master sets the TLM line delays from the step, ehsm.scenario.delays)."""
    return {"experiment.step": H, "recording.decimation": max(1, int(round(DT_OUT / H)))}


def _cosim(job: dict) -> dict:
    from ehsm.runner import run_scenario

    t0 = time.perf_counter()
    overrides = dict(job.get("overrides") or {})
    if job.get("fmu_dir"):
        from ehsm.scenario.reader import fmu_dir_overrides

        overrides = {**fmu_dir_overrides(job["scenario"], job["fmu_dir"]), **overrides}
    res = run_scenario(job["scenario"], job["out"], plot=False, overrides=overrides, progress=False)
    cols = {name: res[name].copy() for name in res.timeseries.dtype.names}
    fmus = {c.get("model", k): c.get("sha256") for k, c in res.manifest.get("components", {}).items()}
    return {"status": res.status, "reason": res.reason, "wall": time.perf_counter() - t0, "columns": cols,
            "fmus": fmus}


def _inputs(spec):
    kind, t_s, amp = spec
    if kind == "current":
        return lambda t: (amp if t >= t_s else 0.0, 0.0, 0.0)
    return lambda t: (0.0, amp if t >= t_s else 0.0, 0.0)


def _reference(job: dict) -> dict:
    t0 = time.perf_counter()
    m = reference_model(job["controller"], job.get("p_supply", 200e5), job.get("gains"), job.get("p_c0", P_C0),
                        job.get("ehsv"))
    spec = job["inputs"]
    tr = m.simulate_scipy(job["t_end"], job["dt"], _inputs(spec), breakpoints=(spec[1],) if spec[1] > 0 else (),
                          rtol=job.get("rtol", 1e-8))
    cols = {"time": tr.t, **{k: tr[k] for k in ("theta", "omega", "i", "p_A", "p_B", "x_spool")}}
    return {"status": "completed", "wall": time.perf_counter() - t0, "columns": cols,
            "D_m": m.motor.displacement}


def run_job(job: dict) -> dict:
    """Entry point of a worker: one co-simulation or one reference solution."""
    try:
        out = _cosim(job) if job["kind"] == "cosim" else _reference(job)
    except Exception as exc:  # noqa: BLE001 - a failed job is reported in the document, not fatal to the others
        out = {"status": "failed", "reason": f"{type(exc).__name__}: {exc}", "wall": 0.0, "columns": {}}
    out["key"] = job["key"]
    return out


def describe(job: dict) -> tuple[str, str]:
    """(source, description) of a job for ``ehsm report --list``: the scenario file it runs, or the reference."""
    if job["kind"] == "cosim":
        source = f"scenarios/{Path(job['scenario']).name}"
        changes = ", ".join(f"{k.removeprefix('components.')} = {v:g}" if isinstance(v, float) else
                            f"{k.removeprefix('components.')} = {v}" for k, v in job["overrides"].items()
                            if not k.startswith("recording."))
        return source, job["what"] + (f" ({changes})" if changes else "")
    kind, t_s, amp = job["inputs"]
    step = f"{amp * 1e3:g} mA current step" if kind == "current" else f"{amp:g} rad set-point step"
    return (f"reference, rtol {job.get('rtol', 1e-8):g}",
            f"{job['what']}: {'open loop' if job['controller'] == 'open' else job['controller']}, {step} at "
            f"{t_s:g} s, {job['t_end']:g} s")


def jobs(work: Path, fmu_dir: Path | None = None) -> list[dict]:
    """Every run of the report, the long co-simulations first; their outputs go to ``work/<key>``, their FMUs come
    from ``fmu_dir`` (None: the scenarios' own paths). ``what``: what the run is for (``--list``)."""
    J = []

    def cosim(key, scen, what, overrides=None):
        J.append({"kind": "cosim", "key": key, "scenario": str(SCEN / scen), "out": str(work / key),
                  "overrides": overrides or {}, "fmu_dir": str(fmu_dir) if fmu_dir is not None else None,
                  "what": what})

    def ref(key, controller, t_end, inputs, what, gains=None, dt=DT_OUT, **kw):
        J.append({"kind": "ref", "key": key, "controller": controller, "t_end": t_end, "dt": dt,
                  "inputs": inputs, "gains": gains, "what": what, **kw})

    # the long co-simulations first so the pool stays busy
    for H in HALVING_STEPS:
        cosim(f"fig15_H{H:g}", "fig15_pdpi.toml", f"Fig. 15, PD-PI closed loop, at H = {H:g} s (step halving)",
              step_overrides(SCEN / "fig15_pdpi.toml", H))
    cosim("fig14", "fig14_pid.toml", "Fig. 14, PID closed loop")
    cosim("default", "default.toml", "the default scenario: HPS-fed axes, PD-PI and PID side by side")
    for H in HALVING_STEPS:
        cosim(f"fig13_H{H:g}", "fig13_open_loop.toml", f"Fig. 13, open loop, at H = {H:g} s (step halving)",
              step_overrides(SCEN / "fig13_open_loop.toml", H))
    cosim("fig14_literal", "fig14_pid_literal.toml", "the paper's PID gains taken literally (K_fb = 1)")
    for H in (1e-5, 5e-6):   # the single-axis PID loop under Gauss-Seidel (the master halves the line delays)
        ov = step_overrides(SCEN / "fig14_pid_literal.toml", H)
        ov.update({"experiment.algorithm": "gauss-seidel", "experiment.stop": 0.1,
                   "components.pid.parameters.K_fb": PID_GAINS["K_fb"]})
        cosim(f"gs_H{H:g}", "fig14_pid_literal.toml", f"the PID loop under Gauss-Seidel at H = {H:g} s", ov)
    cosim("fig09", "fig09_motor.toml", "Fig. 9, motor speed after a throttle step")
    for ps in FIG17_PS:
        for i in FIG17_I:
            cosim(f"fig17_p{ps / 1e5:g}_i{i * 1e3:g}", "fig17_supply.toml",
                  f"Fig. 17, steady speed at {ps / 1e5:g} bar supply, {i * 1e3:g} mA",
                  {"components.valve.ports.P.pressure": ps, "components.valve.parameters.i": i,
                   "components.motor.parameters.p_c0": P_C0_RATIO * ps})
    cosim("fig02", "fig02_hps.toml", "Fig. 2, HPS exit pressure")
    cosim("fig06", "fig06_ehsv.toml", "Fig. 6, servo valve response to a 10 mA step")
    for drop in FLOW_DROPS:     # the servo valve's no-load flow at a valve drop, run until the spool has settled
        cosim(flow_key(drop), "fig06_ehsv.toml", f"Fig. 6 valve's steady no-load flow at {drop / 1e5:g} bar valve drop",
              {"experiment.stop": FLOW_STOP, "recording.variables": ["valve.A_q", "valve.x", "valve.P1", "valve.P2"],
               "components.valve.ports.P.pressure": drop, "components.valve.ports.A.pressure": drop / 2,
               "components.valve.ports.B.pressure": drop / 2})
    # references
    pdpi = pdpi_gains()
    ref("ref_fig13", "open", 0.1, ("current", T_STEP_OL, 0.01), "Fig. 13's reference")
    ref("ref_open_cl", "open", 0.32, ("current", T_STEP_CL, 0.01), "open loop at the closed loop's step time")
    ref("ref_pid", "PID", 0.32, ("ref", T_STEP_CL, 1.0), "Fig. 14's reference", PID_GAINS)
    ref("ref_pdpi", "PDPI", 0.32, ("ref", T_STEP_CL, 1.0), "Fig. 15's reference", pdpi)
    ref("ref_literal", "PID", 0.15, ("ref", T_STEP_CL, 1.0), "the literal gains' reference",
        dict(PID_GAINS, K_fb=1.0))
    ref("ref_pid_long", "PID", 12.0, ("ref", T_STEP_CL, 1.0), "PID steady error over 12 s", PID_GAINS, dt=1e-2,
        rtol=1e-6)
    ref("ref_pdpi_long", "PDPI", 12.0, ("ref", T_STEP_CL, 1.0), "PD-PI steady error over 12 s", pdpi, dt=1e-2,
        rtol=1e-6)
    for k in KFB_GRID:
        ref(f"kfb_{k:g}", "PID", 0.32, ("ref", T_STEP_CL, 1.0), f"feedback gain scaling, K_fb = {k:g}",
            dict(PID_GAINS, K_fb=k), rtol=1e-6)
    for controller, gains in (("PID", PID_GAINS), ("PDPI", pdpi)):   # the servo valve's land geometry near null
        for e_c in LAND_ECCENTRICITIES:
            for r_e in LAND_EDGE_RADII:
                ref(land_key(controller, e_c, r_e), controller, 0.32, ("ref", T_STEP_CL, 1.0),
                    f"land-geometry band, e_c = {e_c:g}, r_e = {r_e * 1e6:g} um", gains,
                    ehsv={"e_c": e_c, "r_e": r_e})
    for ps in FIG17_PS:
        for i in FIG17_I:
            ref(f"ref17_p{ps / 1e5:g}_i{i * 1e3:g}", "open", fig17_stop(), ("current", 0.0, i),
                f"Fig. 17's reference at {ps / 1e5:g} bar", p_supply=ps, p_c0=P_C0_RATIO * ps, rtol=1e-6)
    return J
