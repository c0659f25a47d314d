"""The paper's reproduction as an application of the master: ``ehsm report`` (:mod:`ehsm_report.report`) reruns
every result of Yousef et al. (2021) and regenerates docs/validation.md; :mod:`ehsm_report.paper` holds the
scenarios and hydraulic constants of those runs and the monolithic reference they are measured against.

The master ``ehsm`` imports nothing of this package (its CLI names the ``report`` subcommand's module and imports
it only when that command runs) and nothing of ``ehsm_physics`` (tests/master/test_layers.py).
"""
