"""Physics of the bent-axis electro-hydraulic servo motor (Yousef et al. 2021), free of any FMI code.

One module per subsystem; every model follows the contract of :mod:`ehsm_physics.component`.
"""
from ._numba_cache import install as _install_numba_cache

_install_numba_cache()

__version__ = "0.1.0"
