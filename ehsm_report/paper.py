"""The paper's reproduction settings: which scenarios the report is produced from, the hydraulic constants of its
runs (null line pressure, the PID gains, step times, grids) and the monolithic reference it measures against.

These belong to the application (``ehsm report``, tools/tune_pdpi.py, bench/null_figures.py and the scenario tests),
not to the master ``ehsm``, which knows FMI and nothing about hydraulics.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

from ehsm.scenario.shipped import scenario_dir

SCEN = scenario_dir()
"""The shipped scenarios (package data of ehsm: the repository's scenarios/)."""

SCENARIO_FILES = ("fig02_hps.toml", "fig06_ehsv.toml", "fig09_motor.toml", "fig13_open_loop.toml",
                  "fig14_pid.toml", "fig14_pid_literal.toml", "fig15_pdpi.toml", "fig17_supply.toml",
                  "default.toml")
"""Every scenario file the report is produced from (their hashes are written into the document)."""

FMU_SCRIPTS = "FMU scripts"   # the folder ehsm build reads them from (ehsm_build.build.FMU_SRC)
RESULT_SOURCES = ("ehsm_physics", "ehsm_fmi", "ehsm_format", "ehsm_report", "ehsm.execution.algorithms",
                  "ehsm.execution.loop", "ehsm.execution.call_batch", "ehsm.execution.step_runs", "ehsm.scenario.bonds",
                  "ehsm.scenario.delays", "ehsm.units", "ehsm.scenario.signals", "ehsm.results.metrics", FMU_SCRIPTS)
"""The code the report's figures depend on besides the scenario files (packages and modules by import name, found
wherever they are installed, and the FMU scripts), digested into one hash by :func:`source_digest`: the physics, its FMI
wrappers, the FMU scripts and the vocabulary they share with the master (what the FMUs compute), the report itself (its
runs, metrics and text), and the master's code that changes numbers: the algorithms and the execution loop (the
schedule), the compiled call batch and runs of steps (the schedule's calls, the conversion they apply, the recorded rows
and bond accounts of a run), the bonds and line delays (the rest pressures and delays the master sets), the unit
conversion on connections, the input signals and the step metrics. The rest of the master (CLI, validation, the
recorder's files, SSP) moves values without changing them and is left out, so that editing it does not mark the document
stale."""

P_C0 = 67.54e5          # settled null line pressure at 200 bar (scenarios' p_c0)
P_C0_RATIO = P_C0 / 200e5
H_DEFAULT = 1e-5
HALVING_STEPS = (2e-5, 1e-5, 5e-6)
DT_OUT = 1e-4           # recorded output interval of every closed-loop / open-loop run
FIG17_PS = (100e5, 150e5, 200e5)
FIG17_I = (2e-3, 4e-3, 6e-3, 8e-3, 10e-3)
FIG17_WINDOW = 0.01    # Fig. 17's steady speed: the mean over the last 10 ms of a run
FIG17_LAG = 0.1        # ... settled when it differs by less than FIG17_SETTLED from the mean 0.1 s earlier
FIG17_SETTLED = 1e-3
KFB_GRID = (0.05, 0.06, 0.08, 0.1, 0.12, 0.15, 0.2, 0.5, 1.0)
PID_GAINS = {"K_fb": 0.1, "Kp": 21.0, "Ki": 5.0, "Kd": 0.0}
T_STEP_CL = 0.02        # set-point step time of the closed-loop scenarios
T_STEP_OL = 0.01        # current step time of fig13
FLOW_DROPS = (200e5, 70e5)     # the servo valve's no-load flow: at the Fig. 6 test's drop, at the catalogue's 70 bar
FLOW_STOP = 0.15               # ... run this long (the current steps at 5 ms) and read at the end when settled:
FLOW_WINDOW = 0.05             # ... it changed by less than FLOW_SETTLED over the last FLOW_WINDOW
FLOW_SETTLED = 1e-4
LAND_EDGE_RADII = (0.0, 0.5e-6, 1e-6, 2e-6)   # servo valve r_e of the land-geometry band: sharp to 2 um
LAND_ECCENTRICITIES = (0.0, 0.5, 1.0)           # ... and e_c: concentric to touching the bore


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def scenario_hashes() -> dict[str, str]:
    """SHA-256 of every scenario file the report is produced from (written into the document)."""
    return {name: sha256(SCEN / name) for name in SCENARIO_FILES}


def locate(source: str) -> Path:
    """Where an entry of :data:`RESULT_SOURCES` is: a package's folder, a module's file, the FMU scripts' folder."""
    import importlib.util

    if source == FMU_SCRIPTS:
        from ehsm_build.build import FMU_SRC

        return Path(FMU_SRC)
    spec = importlib.util.find_spec(source)
    if spec is None or spec.origin is None:
        raise FileNotFoundError(f"{source}: a source of the report's figures (RESULT_SOURCES) is not importable")
    return Path(spec.origin).parent if spec.submodule_search_locations else Path(spec.origin)


def source_files() -> dict[str, Path]:
    """Every file of :data:`RESULT_SOURCES` (caches left out), keyed by entry and path inside it (the same keys in a
    checkout and in an installed copy: ehsm_fmi's link to the FMU scripts, a copy in a wheel, is left to their own
    entry). A source that is missing is an error, not a silently smaller digest."""
    files = {}
    for source in RESULT_SOURCES:
        path = locate(source)
        if path.is_file():
            files[source] = path
        elif path.is_dir():
            files.update({f"{source}/{f.relative_to(path).as_posix()}": f for f in path.rglob("*")
                          if f.is_file() and f.suffix != ".pyc"
                          and not {"__pycache__", "fmu_src"} & set(f.relative_to(path).parts)})
        else:
            raise FileNotFoundError(f"{path}: a source of the report's figures (RESULT_SOURCES, {source}) is missing")
    return files


def source_digest() -> str:
    """One SHA-256 over the keys and contents of :func:`source_files`, in sorted order: any change to the code the
    figures depend on changes it."""
    digest = hashlib.sha256()
    for key, path in sorted(source_files().items()):
        data = path.read_bytes()
        digest.update(f"{key}\0{len(data)}\0".encode())
        digest.update(data)
    return digest.hexdigest()


def fig17_stop() -> float:
    """The horizon of the Fig. 17 runs, as written in fig17_supply.toml (the reference runs take the same)."""
    from ehsm.scenario.reader import read_document

    return float(read_document(SCEN / "fig17_supply.toml").data["experiment"]["stop"])


def steady_speed(t, omega) -> tuple[float, float]:
    """(steady speed, drift) of a constant-current run: the mean speed over the last FIG17_WINDOW and its relative
    change from the same window FIG17_LAG earlier; the speed counts as settled when |drift| < FIG17_SETTLED."""
    import numpy as np

    t, omega = np.asarray(t), np.asarray(omega)
    end = t[-1]
    if end - t[0] < FIG17_LAG + FIG17_WINDOW:
        raise ValueError(f"a run of {end - t[0]:g} s is too short for the settled-speed test "
                         f"({FIG17_LAG + FIG17_WINDOW:g} s)")
    last = float(np.mean(omega[t >= end - FIG17_WINDOW]))
    before = float(np.mean(omega[(t >= end - FIG17_LAG - FIG17_WINDOW) & (t <= end - FIG17_LAG)]))
    return last, (last - before) / last


def reference_model(controller: str, p_supply: float = 200e5, gains: dict | None = None, p_c0: float = P_C0,
                    ehsv: dict | None = None):
    """The monolithic reference with a constant supply and the chambers and lines starting at p_c0; ``ehsv``:
    servo valve parameters other than its defaults."""
    from ehsm_physics.reference import ReferenceModel

    return ReferenceModel(controller=controller, supply="constant", p_supply=p_supply, controller_params=gains,
                          motor={"p_c0": p_c0}, ehsv=ehsv)


def flow_key(drop: float) -> str:
    """The report job of the servo valve's steady no-load flow at the valve drop ``drop`` (Pa)."""
    return f"fig06_flow{drop / 1e5:g}bar"


def settled_value(t, y, window: float = FLOW_WINDOW) -> tuple[float, float]:
    """(last value, relative change over the last ``window``) of a run; the value counts as settled when the change
    is below FLOW_SETTLED."""
    import numpy as np

    t, y = np.asarray(t), np.asarray(y)
    if t[-1] - t[0] < window:
        raise ValueError(f"a run of {t[-1] - t[0]:g} s is too short for the settled test ({window:g} s)")
    before = float(np.interp(t[-1] - window, t, y))
    return float(y[-1]), (float(y[-1]) - before) / float(y[-1])


def land_key(controller: str, e_c: float, r_e: float) -> str:
    """The report job of one point of the land-geometry band."""
    return f"land_{controller}_e{e_c:g}_r{r_e * 1e6:g}"


def pdpi_gains() -> dict:
    """The PD-PI gains as written in fig15_pdpi.toml (the scenario is the source of truth)."""
    from ehsm.scenario.reader import read_document

    data = read_document(SCEN / "fig15_pdpi.toml").data
    return dict(data["components"]["pdpi"]["parameters"])
