"""Tools around the EHSM FMUs: the co-simulation master, scenario runner, builder and validators.

This layer knows FMI and nothing about hydraulics.
"""
__version__ = "0.1.0"
