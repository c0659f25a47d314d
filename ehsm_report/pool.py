"""The jobs of ``ehsm report`` on a process pool: progress lines with an overall ETA, and a clean end on SIGINT or
SIGTERM (queued runs cancelled, workers ended, nothing written)."""
from __future__ import annotations

import signal
import time

from .jobs import run_job



class Interrupted(BaseException):
    """SIGINT or SIGTERM reached the report: stop, end the workers, write nothing."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_SIGNALLED: list[int] = []
"""Signals received: an Interrupted raised inside an FMU call may be swallowed by the FMU's wrapper (a failed
step), so the in-process loop also checks this after each job."""


def _raise_interrupted(signum, frame):
    _SIGNALLED.append(signum)
    raise Interrupted(signum)


def _worker_init() -> None:
    """Workers leave SIGINT to the parent (a terminal sends it to the whole process group); the parent ends them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def job_cost(job: dict) -> float:
    """Relative cost of a job for the ETA: communication steps x components for a co-simulation, output points of
    the reference solution for a reference (the two are calibrated separately, :class:`Eta`)."""
    if job["kind"] != "cosim":
        return job["t_end"] / job["dt"]
    from ehsm.scenario.reader import read_document

    data = read_document(job["scenario"]).data
    ov = job.get("overrides") or {}
    exp = data.get("experiment", {})
    stop = ov.get("experiment.stop", exp.get("stop", 1.0))
    step = ov.get("experiment.step", exp.get("step", 1e-5))
    return (stop - exp.get("start", 0.0)) / step * max(1, len(data.get("components", {})))


class Eta:
    """Overall ETA from the wall time per unit cost measured on the finished jobs of each kind; a kind not
    measured yet borrows the other's rate, and before any job has finished there is no estimate."""

    def __init__(self, J: list[dict], n_jobs: int):
        self.cost = {j["key"]: (j["kind"], job_cost(j)) for j in J}
        self.n_jobs = max(1, n_jobs)
        self.done: dict[str, float] = {}

    def finished(self, key: str, wall: float) -> None:
        self.done[key] = wall

    def seconds(self) -> float | None:
        rate = {}
        for kind in ("cosim", "ref"):
            keys = [k for k in self.done if self.cost[k][0] == kind]
            work = sum(self.cost[k][1] for k in keys)
            if keys and work > 0:
                rate[kind] = sum(self.done[k] for k in keys) / work
        if not rate:
            return None
        left = [(kind, c) for k, (kind, c) in self.cost.items() if k not in self.done]
        return sum(c * rate.get(kind, next(iter(rate.values()))) for kind, c in left) / self.n_jobs


def _clock(seconds: float | None) -> str:
    if seconds is None:
        return "ETA after the first run"
    m, s = divmod(int(round(seconds)), 60)
    return f"ETA {m} min {s:02d} s" if m else f"ETA {s} s"


def execute(J: list[dict], n_jobs: int, log, heartbeat: float = 60.0) -> dict[str, dict]:
    """Run the jobs, ``n_jobs`` at a time in worker processes (in this process when 1). Raises
    :class:`Interrupted` on SIGINT / SIGTERM after the queued runs are cancelled and every worker has ended."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    results: dict[str, dict] = {}
    eta = Eta(J, n_jobs)
    t0 = time.perf_counter()

    def finished(r: dict) -> None:
        results[r["key"]] = r
        eta.finished(r["key"], r["wall"])
        log(f"[{len(results):2d}/{len(J)}] {r['key']:24s} {r['status']:9s} {r['wall']:7.1f} s   "
            f"(elapsed {time.perf_counter() - t0:6.0f} s, {_clock(eta.seconds())})")

    if n_jobs <= 1:
        for j in J:
            finished(run_job(j))
            if _SIGNALLED:
                raise Interrupted(_SIGNALLED[-1])
        return results
    pool = ProcessPoolExecutor(n_jobs, mp_context=mp.get_context("spawn"), initializer=_worker_init)
    try:
        pending = {pool.submit(run_job, j) for j in J}
        last = time.perf_counter()
        while pending:
            done, pending = wait(pending, timeout=min(heartbeat, 5.0), return_when=FIRST_COMPLETED)
            for f in done:
                finished(f.result())
                last = time.perf_counter()
            if pending and time.perf_counter() - last >= heartbeat:
                log(f"[{len(results):2d}/{len(J)}] running: {sum(f.running() for f in pending)}, queued: "
                    f"{sum(not f.running() for f in pending)}   (elapsed {time.perf_counter() - t0:6.0f} s, "
                    f"{_clock(eta.seconds())})")
                last = time.perf_counter()
    except BaseException:
        _end_workers(pool)
        raise
    pool.shutdown(wait=True)
    return results


def _end_workers(pool) -> None:
    """Cancel the queued runs and end the worker processes (SIGTERM, then SIGKILL after 5 s); a second Ctrl-C
    meanwhile is ignored, so it cannot cut the clean-up short."""
    import multiprocessing as mp

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    pool.shutdown(wait=False, cancel_futures=True)
    workers = mp.active_children()
    for p in workers:
        p.terminate()
    deadline = time.monotonic() + 5.0
    for p in workers:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join(1.0)
