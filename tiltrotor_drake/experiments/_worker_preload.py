"""Imported by the protocol's fork server (:mod:`tiltrotor_drake.experiments.workers`) before it forks.

It loads what every worker needs before its first run or figure: the protocol and its simulation stack
(pydrake), the figures (matplotlib, whichever backend it picks; this module does not choose one) and the
model kernel. A failure here only costs speed: the worker imports what it needs itself.
"""

try:
    import matplotlib.pyplot  # noqa: F401  (the figures)

    import tiltrotor_drake.experiments.plotting  # noqa: F401
    import tiltrotor_drake.experiments.reproduce  # noqa: F401  (pydrake, the closed loop, the runs)
    from tiltrotor_drake.model.kernel import float_kernel

    float_kernel()
except Exception:  # noqa: BLE001 — an optimization only: never break the server
    pass
