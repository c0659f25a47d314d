"""Compile the master's own numba helpers into numba's cache, so that no run compiles them: ``ehsm build`` calls
:func:`compile_helpers` after building the FMUs (their kernels are the physics' cache, filled by its smoke run)."""
from __future__ import annotations


def compile_helpers() -> None:
    """The adaptive step's change measure, the finite check of the outputs, the compiled call batch, the compiled
    runs of steps, the bond monitor's and the recorder's kernels, each called once on dummy arguments."""
    import numpy as np

    from ehsm.execution.algorithms.adaptive import relative_change
    from ehsm.execution.call_batch import warm as warm_call_batch
    from ehsm.execution.step_runs import all_finite
    from ehsm.execution.step_runs import warm as warm_step_runs
    from ehsm.observers.quality import BondMonitor, bond_accounts, bond_step
    from ehsm.observers.recorder import record_row

    relative_change(np.zeros(1), np.zeros(1, dtype=np.intp), np.zeros(1), np.zeros(1), 1e-6, 1e-4)
    all_finite(np.zeros(1))
    warm_call_batch()
    warm_step_runs()
    bonds = (np.zeros((5, 1), dtype=np.intp), np.ones((2, 1)), np.ones(1, dtype=bool),
             np.zeros((len(BondMonitor.ACCOUNTS), 1)))
    bond_accounts(np.zeros(1), *bonds[:3], 1e-4, bonds[3])
    bond_step(np.zeros(1), 1e-4, *bonds, np.zeros(1))
    record_row(np.zeros(1), 0.0, np.zeros(1, dtype=np.intp), np.ones(1, dtype=np.intp), np.zeros((1, 2)),
               np.array([0, 0, 1], dtype=np.int64), np.zeros(1))
