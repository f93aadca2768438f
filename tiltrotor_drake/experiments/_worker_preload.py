"""Imported by the protocol's fork server (:mod:`tiltrotor_drake.experiments.workers`) before it forks.

It loads what every worker needs before its first run or figure: the protocol and its simulation stack
(pydrake), the figures (matplotlib, whichever backend it picks; this module does not choose one) and the
model kernel when numba has cached it. It compiles nothing: on a fresh install the protocol's main process
compiles the kernels once (with one message) while this server imports, and the workers load them from
the cache. A failure here only costs speed: the worker imports what it needs itself.

Then it freezes what it has made (:func:`gc.freeze`): a worker's cyclic garbage collections never scan
those 220,000 objects. Without it the first full collection of every worker, during its first run, walked
them all (0.2 s) and wrote to each one's header, copying the pages it shares with the server.
"""

try:
    import matplotlib.pyplot  # noqa: F401  (the figures)

    import tiltrotor_drake.experiments.plotting  # noqa: F401
    import tiltrotor_drake.experiments.reproduce  # noqa: F401  (pydrake, the closed loop, the runs)
    from tiltrotor_drake.model import _generated_model_float, _reference_kernel
    from tiltrotor_drake.model.kernel import float_kernel, has_cache_index

    if all(has_cache_index(f) for f in (_generated_model_float.model_terms, _generated_model_float.state_derivative,
                                        _generated_model_float.checked_state_derivative,
                                        _reference_kernel.reference_inputs)):
        float_kernel()  # loads the cache (a compilation would race the main process's, with its own message)
except Exception:  # noqa: BLE001 — an optimization only: never break the server
    pass

import gc  # noqa: E402

gc.freeze()  # what the server holds when it forks: long-lived in every worker
