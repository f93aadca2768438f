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
    """The fork-server context with :data:`PRELOAD` (spawn where the platform has no fork server)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([PRELOAD])  # applies when the server starts (once per process)
    return ctx


def start_fork_server() -> None:
    """Start the fork server now (it imports :data:`PRELOAD` in the background); a no-op without one."""
    ctx = context()
    if ctx.get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


def pool(jobs: int) -> concurrent.futures.ProcessPoolExecutor | None:
    """``jobs`` worker processes forked from the server (spawned without one), or None for ``jobs`` ≤ 1."""
    if jobs <= 1:
        return None
    return concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=context())


def preloaded() -> bool:
    """Whether this process already holds what :data:`PRELOAD` imports (true in a forked worker)."""
    import sys

    return all(name in sys.modules for name in (PRELOAD, "tiltrotor_drake.experiments.reproduce", "pydrake"))
