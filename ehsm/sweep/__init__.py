"""Parameter sweeps on Dask: the ``[sweep]`` section of a scenario, one whole co-simulation per variant in its
own worker process, a gathered table, plots and resume from the status files on disk.

May import: base, slaves, observers, execution, scenario, results, ssp, validate, pipeline (ehsm.layers).
"""
from ehsm.sweep.execute import SweepError, SweepResult, dask_client, run_sweep
from ehsm.sweep.spec import Factor, SweepSpec, Variant, load_sweep, run_id
from ehsm.sweep.summary import METRIC_KINDS, Metric, summary

__all__ = ["Factor", "Metric", "METRIC_KINDS", "SweepError", "SweepResult", "SweepSpec", "Variant", "dask_client",
           "load_sweep", "run_id", "run_sweep", "summary"]
