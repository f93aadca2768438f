"""Worker processes of the Chapter 5 protocol, forked from one server that has imported the toolkit.

A spawned worker starts a fresh interpreter and imports pydrake, numba's cached kernels, pandas and
matplotlib itself: about 3 s of CPU per worker before its first run, on a machine with as many cores as
workers. A fork server (:mod:`multiprocessing.forkserver`, POSIX) does that once: it imports
:mod:`tiltrotor_drake.experiments._worker_preload` (the protocol, the figures, the model and controller
kernels) and every worker is a fork of it, with nothing to load. The server holds no Drake object when it
forks and runs no thread of its own beyond BLAS's idle pool; workers still receive only plain configs.

This module is light on purpose: the command line starts the server (:func:`start_fork_server`) before it
imports the protocol itself, so that the two imports overlap.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing

#: What the fork server imports before it forks a worker.
PRELOAD = "tiltrotor_drake.experiments._worker_preload"


def context() -> multiprocessing.context.BaseContext:
    """The fork-server context with :data:`PRELOAD`, its server running (it imports the preload in the
    background); spawn where the platform has no fork server or it cannot start (e.g. no socket in TMPDIR)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([PRELOAD])  # applies when the server starts (once per process)
    from multiprocessing import forkserver

    try:
        forkserver.ensure_running()  # a no-op once it runs
    except OSError:
        return multiprocessing.get_context("spawn")
    return ctx


def start_fork_server() -> None:
    """Start the fork server now, so that it imports :data:`PRELOAD` while the caller goes on."""
    context()


def pool(jobs: int) -> concurrent.futures.ProcessPoolExecutor | None:
    """``jobs`` worker processes forked from the server (spawned without one), or None for ``jobs`` ≤ 1."""
    if jobs <= 1:
        return None
    return concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=context())


def preloaded() -> bool:
    """Whether this process already holds what :data:`PRELOAD` imports (true in a forked worker)."""
    import sys

    return all(name in sys.modules for name in (PRELOAD, "tiltrotor_drake.experiments.reproduce", "pydrake"))
