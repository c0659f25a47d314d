"""The TLM line delays the master sets from the schedule that runs the system.

A TLM line carries the volume it stands for only when its delay is half of the exchange round trip of
the schedule that runs (:meth:`ehsm.execution.algorithms.base.Algorithm.round_trip_steps`: 2 steps under Jacobi, 1 under
Gauss-Seidel), measured in the slower partner's step. The master therefore sets, on every component with C-type
ports, ``line_delay_steps = k``: the delay in the component's own steps, so it follows --step, step halving, sweeps
over the step and adaptive steps, with ``k = round_trip / 2 * max(m_C, m_Q) / m_C`` for step multiples m. A
``line_delay_steps`` the scenario pins is refused unless it is the one that fits; ``line_delay_steps = 0`` (a fixed
delay ``T_line``) is accepted only on a fixed step with ``T_line = k H``. Otherwise ``T_line`` is left as it is: it
is only the delay of the impedance published before the first step (the FMU cannot know the host's step then), so
a third-party host running the same FMUs and parameters reproduces the master bit for bit.

The bonds themselves, and the pressure each line rests at before t = 0, are :mod:`ehsm.scenario.bonds`.
"""
from __future__ import annotations


def own_line_delays(r, experiment, components: dict, port_bonds, algorithm) -> list[str]:
    """Set ``line_delay_steps`` and ``T_line`` of every component with C-type ports from the schedule of
    ``algorithm`` (the class: its exchange round trip, whether its step varies); refuse pinned values that do not
    fit. Returns one line per component saying what was set (for the manifest)."""
    round_trip = algorithm.round_trip_steps(experiment.params)
    variable_step = algorithm.variable_step
    partners: dict[str, list[str]] = {}
    for b in port_bonds:
        partners.setdefault(b.c[0], []).append(b.q[0])
    notes = []
    for name, comp in components.items():
        c_ports = [p for p in comp.info.ports.values() if p.role == "C"]
        if not c_ports:
            continue
        steps_param, delay_param = c_ports[0].delay_steps, c_ports[0].delay
        if any((p.delay_steps, p.delay) != (steps_param, delay_param) for p in c_ports):
            r.error(f"components.{name}", "its C-type ports name different line-delay parameters")
            continue
        m_c = comp.step_multiple
        ks = {round_trip / 2 * max(m_c, components[q].step_multiple) / m_c for q in partners.get(name, [])}
        if len(ks) > 1:
            r.error(f"components.{name}.step_multiple", f"its lines are bonded to components with different step "
                    f"multiples, which would need different line delays ({', '.join(f'{k:g}' for k in sorted(ks))} "
                    f"steps) from its one parameter {steps_param}; give the partners the same step_multiple")
            continue
        k = ks.pop() if ks else round_trip / 2
        h = experiment.step * m_c
        delay = k * h
        schedule = f"{experiment.algorithm}, step {experiment.step:g} s" + (f", step_multiple {m_c}" if m_c > 1
                                                                             else "")
        pinned_k = comp.parameters.get(steps_param)
        pinned_t = comp.parameters.get(delay_param)
        where = f"components.{name}.parameters"
        fixed = pinned_k is not None and pinned_k == 0
        if pinned_k is not None and not fixed and not _same(pinned_k, k):
            r.error(f"{where}.{steps_param}", f"{steps_param} = {pinned_k:g} does not fit the schedule ({schedule}): "
                    f"the lines of '{name}' need {steps_param} = {k:g} (half the exchange round trip of "
                    f"{round_trip} step(s)); remove the key: the master sets it")
            continue
        if fixed and variable_step:
            r.error(f"{where}.{steps_param}", f"{steps_param} = 0 fixes the line delay, which cannot follow the "
                    f"step of '{experiment.algorithm}'; remove the key (the master sets {steps_param} = {k:g})")
            continue
        if fixed and (pinned_t is None or not _same(pinned_t, delay)):
            given = f"{delay_param} = {pinned_t:g} s" if pinned_t is not None else f"the FMU's default {delay_param}"
            r.error(f"{where}.{steps_param}", f"{steps_param} = 0 fixes the line delay at {given}, which fits no "
                    f"schedule of this run ({schedule}): the lines of '{name}' need {delay_param} = {delay:g} s "
                    f"({k:g} step(s)); remove {steps_param}: the master sets {steps_param} = {k:g}")
            continue
        if not fixed:
            comp.parameters[steps_param] = k
        notes.append(f"{name}: {steps_param} = {k:g}, line delay {delay:.6g} s ({schedule})")
    return notes


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b))
