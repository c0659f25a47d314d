"""Parameter sweeps on Dask: the ``[sweep]`` section of a scenario, one whole co-simulation per variant in its
own worker process, a gathered table, plots and resume from the status files on disk."""
from .execute import SweepError, SweepResult, dask_client, run_sweep
from .summary import METRIC_KINDS, Metric, summary
from .spec import Factor, SweepSpec, Variant, load_sweep, run_id

__all__ = ["Factor", "Metric", "METRIC_KINDS", "SweepError", "SweepResult", "SweepSpec", "Variant", "dask_client",
           "load_sweep", "run_id", "run_sweep", "summary"]
