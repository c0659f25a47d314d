"""What is made of a run once it has been recorded.

- :mod:`.metrics`: step-response figures (rise, overshoot, settling, steady error, crossings);
- :mod:`.control`: the control summary of every closed-loop axis of a run;
- :mod:`.plotting`: the scenario's plots;
- :mod:`.output`: the sinks a run's outputs go to (in memory, or a staged folder published whole).

May import: base, slaves, observers, execution, scenario (ehsm.layers).
"""
