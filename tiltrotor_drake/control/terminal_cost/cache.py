"""The design cache: keys, the packaged and user cache directories, and :func:`solve_terminal_cost`.

A design is stored as ``.npz`` under a SHA-256 key of everything that defines it (the backend
excluded); the package ships the default designs in ``tiltrotor_drake/data/terminal_cost/``.
A design loaded from either directory is verified again against freshly linearized vertex models.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from tiltrotor_drake.control.linearization import Weights, default_weights
from tiltrotor_drake.control.terminal_cost.formulation import formulate_terminal_cost_program
from tiltrotor_drake.control.terminal_cost.problem import (
    InitialState,
    TerminalCostProblem,
    TerminalCostSettings,
    TerminalObjective,
    build_problem,
)
from tiltrotor_drake.control.terminal_cost.solve import TerminalCostResult, solve_program
from tiltrotor_drake.control.terminal_cost.verification import verify_terminal_cost
from tiltrotor_drake.model.params import TiltrotorParams

#: Bump when the formulation changes so old cache files are not reused.
FORMULATION_VERSION = 1
#: Package directory of the committed default designs.
PACKAGE_DATA_DIR = Path(__file__).resolve().parents[2] / "data" / "terminal_cost"
#: Environment variable overriding the user cache directory.
CACHE_ENV = "TILTROTOR_CACHE_DIR"


def design_key(params: TiltrotorParams, weights: Weights, settings: TerminalCostSettings) -> str:
    """SHA-256 (hex) of everything that defines a design (the backend excluded)."""
    payload = {
        "version": FORMULATION_VERSION,
        "params": [repr(float(v)) for v in params.as_vector()] + [repr(float(v)) for v in params.friction],
        "weights": [repr(float(v)) for v in weights.as_vector()],
        "box": [[repr(v) for v in row] for row in settings.acceleration_box],
        "kind": settings.kind.value,
        "sample_time": repr(float(settings.sample_time)),
        "discretization": settings.discretization.value,
        "margin": repr(float(settings.margin)),
        "x0": settings.x0.value if isinstance(settings.x0, InitialState) else [repr(v) for v in settings.x0],
        "yaw": repr(float(settings.yaw)),
    }
    if settings.objective is not TerminalObjective.INITIAL_STATE:  # keeps the keys of the shipped designs
        payload["objective"] = settings.objective.value
    if settings.reference != "dissertation":  # vertex models: the exact linearizations at the box's vertices
        payload["reference"] = f"{settings.reference}:exact-vertices"
    if settings.uncertainty > 0:
        payload["uncertainty"] = repr(float(settings.uncertainty))
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def cache_dir() -> Path:
    """User cache directory: ``$TILTROTOR_CACHE_DIR/terminal_cost`` or ``~/.cache/tiltrotor_drake/terminal_cost``."""
    base = os.environ.get(CACHE_ENV)
    root = Path(base).expanduser() if base else Path.home() / ".cache" / "tiltrotor_drake"
    return root / "terminal_cost"


def cache_filename(settings: TerminalCostSettings, key: str) -> str:
    return f"{settings.kind.value}-{key[:20]}.npz"


def save_design(path: Path, result: TerminalCostResult) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(
        tmp,
        L=result.L,
        K=result.K,
        M=result.M,
        Y=result.Y,
        kappa=result.kappa,
        meta=json.dumps(
            {
                "solver": result.solver,
                "status": result.status,
                "solve_time_s": result.solve_time_s,
                "residuals": jsonable(result.residuals),
                "key": result.key,
            }
        ),
    )
    os.replace(tmp, path)


def jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


def load_design(path: Path, problem: TerminalCostProblem, key: str) -> TerminalCostResult | None:
    t0 = time.perf_counter()
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            if meta.get("key") != key:
                return None
            L, K, M, Y = (np.array(data[k]) for k in ("L", "K", "M", "Y"))
            kappa = float(data["kappa"])
    except (OSError, KeyError, ValueError):
        return None
    ver = verify_terminal_cost(L, K, problem)
    return TerminalCostResult(
        L, K, M, Y, kappa, meta["solver"], meta["status"], meta["residuals"], meta["solve_time_s"], ver,
        from_cache=path, key=key, load_time_s=time.perf_counter() - t0,
    )


def solve_terminal_cost(
    params: TiltrotorParams | None = None,
    weights: Weights | None = None,
    settings: TerminalCostSettings | None = None,
    use_cache: bool = True,
    write_cache: bool = True,
    verbose: bool = False,
) -> TerminalCostResult:
    """The verified terminal cost (L, K) for a design, from the cache or by solving (3.47).

    Looks first in the package data directory, then in :func:`cache_dir`; solves with
    ``settings.backend`` otherwise and (if ``write_cache``) stores the result in the user
    cache. A cached design is re-verified against freshly linearized vertex models.

    Parameters
    ----------
    params : plant parameters (default Table 1).
    weights : Σ_ρ, Σ_λ (default (4.43–4.45) at the hover equilibrium of ``params``).
    settings : model kind, box, t_s, margin, x₀, backend.
    use_cache, write_cache : read / write the on-disk cache.
    verbose : print solver progress.

    Raises
    ------
    TerminalCostError : the SDP is infeasible, the solver fails, or verification fails.
    ImportError : cvxopt is needed and missing.
    """
    params = params if params is not None else TiltrotorParams()
    weights = weights if weights is not None else default_weights(params)
    settings = settings if settings is not None else TerminalCostSettings()
    problem = build_problem(params, weights, settings)
    key = design_key(params, weights, settings)
    name = cache_filename(settings, key)
    if use_cache:
        for directory in (PACKAGE_DATA_DIR, cache_dir()):
            path = directory / name
            if path.is_file():
                hit = load_design(path, problem, key)
                if hit is not None:
                    return hit
    tcp = formulate_terminal_cost_program(problem)
    result = solve_program(tcp, settings.backend, verbose=verbose)
    result.key = key
    if write_cache:
        save_design(cache_dir() / name, result)
    return result

