"""The execution (libcosim vocabulary): a system of slaves stepped through time.

- :mod:`.loop`: :class:`~.loop.Execution`, the loop of events, ``algorithm.advance`` and observers;
- :mod:`.algorithms`: the co-simulation algorithms, their typed options and the exchange of values between slaves;
- :mod:`.call_batch` and :mod:`.step_runs`: the fixed step's compiled FMI calls and runs of steps;
- :mod:`.checkpoint`: checkpoint files and the execution's checkpoint writer;
- :mod:`.watchdog`: the timeout on every FMU call.

May import: base, slaves, observers (ehsm.layers).
"""
