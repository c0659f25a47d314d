"""The version of the master (``ehsm --version``, checkpoints, SSP packages' generationTool).

Its own module so that what records the version imports it, not the package facade (which loads :mod:`ehsm.api`
on first use, itself importing what records the version).
"""
__version__ = "0.1.0"
