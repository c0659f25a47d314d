"""Slaves (libcosim vocabulary): what the master steps, behind one interface.

- :mod:`.slave`: the FMU slave (FMI 2.0 and 3.0 through fmpy) and its model info, the :class:`~.slave.Slave`
  interface in-process slaves implement;
- :mod:`.mock`: in-process mock slaves (linear state-space systems) for algorithms tested before any FMU exists;
- :mod:`.ports`: the TLM port annotations of a model description;
- :mod:`.archive`: safe unpacking of FMU and SSP archives.

May import: base (ehsm.layers).
"""
