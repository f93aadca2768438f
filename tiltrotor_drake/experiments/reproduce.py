"""``tiltrotor reproduce``: the Chapter 5 protocol end to end, beside the dissertation's Tables 5 and 6.

Nine runs — {LQR, I-SSMPC, NI-SSMPC} × {nominal, +30 %, −30 %} — on the embedded
default scenarios (:func:`tiltrotor_drake.experiments.scenarios.chapter5_scenario`, identical to
``diagrams/ch5_*.yaml``), then ``mse.csv``, ``tv.csv``, ``report.md`` (our tables, the
dissertation's, their ratio, and a pass/fail check of each qualitative claim of
Sections 5.5 and 7 with the numbers) and figures in the style of Figures 9–20.
"""

from __future__ import annotations

import concurrent.futures
import json
import multiprocessing
import pathlib
import sys
import tempfile
import time
from typing import Any

import numpy as np
import pandas as pd

from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.errors import ArgumentParser, positive_float, positive_int
from tiltrotor_drake.experiments.outputs import check_output_dir
from tiltrotor_drake.experiments.scenarios import _parse_enum, chapter5_scenario, scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.kernel import float_kernel
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES

CONTROLLERS: tuple[str, ...] = ("lqr", "i_ssmpc", "ni_ssmpc")
CASES: dict[str, float] = {"nominal": 0.0, "plus30": 0.3, "minus30": -0.3}
LABELS = {"lqr": "LQR", "i_ssmpc": "I-SSMPC", "ni_ssmpc": "NI-SSMPC"}

#: Table 5 of the dissertation (TV index, nominal case; units as printed).
TABLE_5: dict[str, dict[str, float]] = {
    "f_r": {"lqr": 24.681662, "i_ssmpc": 14.171920, "ni_ssmpc": 17.427798},
    "f_l": {"lqr": 22.775579, "i_ssmpc": 13.044563, "ni_ssmpc": 16.526173},
    "tau_r": {"lqr": 4.594553, "i_ssmpc": 3.891857, "ni_ssmpc": 4.362787},
    "tau_l": {"lqr": 6.005928, "i_ssmpc": 5.260038, "ni_ssmpc": 6.226658},
}
#: Table 6 of the dissertation (MSE index, nominal case) [m², rad²].
TABLE_6: dict[str, dict[str, float]] = {
    "x": {"lqr": 0.001327, "i_ssmpc": 0.000326, "ni_ssmpc": 0.000293},
    "y": {"lqr": 0.000267, "i_ssmpc": 0.000075, "ni_ssmpc": 0.000068},
    "z": {"lqr": 0.000043, "i_ssmpc": 0.000005, "ni_ssmpc": 0.000006},
    "phi": {"lqr": 0.002986, "i_ssmpc": 0.002293, "ni_ssmpc": 0.002290},
    "theta": {"lqr": 0.009667, "i_ssmpc": 0.008594, "ni_ssmpc": 0.008568},
    "psi": {"lqr": 0.000148, "i_ssmpc": 0.000059, "ni_ssmpc": 0.000050},
    "alpha_r": {"lqr": 0.030251, "i_ssmpc": 0.025467, "ni_ssmpc": 0.025455},
    "alpha_l": {"lqr": 0.012984, "i_ssmpc": 0.011369, "ni_ssmpc": 0.011358},
    "gamma_1": {"lqr": 0.008005, "i_ssmpc": 0.013034, "ni_ssmpc": 0.013028},
    "gamma_2": {"lqr": 0.012706, "i_ssmpc": 0.015684, "ni_ssmpc": 0.015669},
}


#: Extra nominal runs that explain the claims that do not reproduce (``--diagnostics``):
#: label → (controller, overrides).
DIAGNOSTICS: dict[str, tuple[str, list[str]]] = {
    "i_ssmpc_integral_clamp": ("i_ssmpc", ["controller.integral_limit=anti_windup"]),
    "ni_ssmpc_integral_clamp": ("ni_ssmpc", ["controller.integral_limit=anti_windup"]),
    "ni_ssmpc_riccati_M5": ("ni_ssmpc", ["controller.terminal_cost=riccati", "controller.control_horizon=5"]),
    "ni_ssmpc_riccati_M5_unconstrained": ("ni_ssmpc", ["controller.terminal_cost=riccati", "controller.control_horizon=5",
                                                       "controller.state_constraints=false", "controller.integral_limit=none"]),
}


def _run_one(job: dict[str, Any]) -> dict[str, Any]:
    """Worker: run one scenario from plain values, save its time series, return metrics (never raises)."""
    t0 = time.perf_counter()
    try:
        scenario = chapter5_scenario(job["controller"], job["uncertainty"], job["duration"])
        scenario = _with_overrides(scenario, job.get("overrides", []))
        results = run_scenario(scenario)
        path = pathlib.Path(job["out"]) / "runs" / f"{job['controller']}_{job['case']}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        results.frame.to_parquet(path, index=False)
        return {**job, "status": results.status, "reason": results.reason, "metrics": results.metrics,
                "wall_time_s": results.wall_time, "simulated_s": results.simulated_time, "frame": str(path)}
    except Exception as err:
        return {**job, "status": "failed", "reason": f"{type(err).__name__}: {err}", "metrics": {},
                "wall_time_s": time.perf_counter() - t0}


def _with_overrides(scenario, overrides: list[str]):
    if not overrides:
        return scenario
    return scenario_from_dict(scenario.to_dict(), overrides)


def run_protocol(out_dir: pathlib.Path, jobs: int = 1, duration: float = 100.0, overrides: list[str] | None = None,
                 progress: bool = True, controllers=CONTROLLERS, cases=tuple(CASES),
                 diagnostics: bool = False) -> list[dict[str, Any]]:
    """Run the nine (or the selected) Chapter 5 runs, ``jobs`` at a time, in separate processes.

    With ``diagnostics`` the nominal runs of :data:`DIAGNOSTICS` are added (``case`` = their label).
    """
    todo = [{"controller": c, "case": k, "uncertainty": CASES[k], "duration": duration, "out": str(out_dir),
             "overrides": list(overrides or [])} for k in cases for c in controllers]
    if diagnostics:
        todo += [{"controller": c, "case": label, "uncertainty": 0.0, "duration": duration, "out": str(out_dir),
                  "overrides": list(overrides or []) + extra} for label, (c, extra) in DIAGNOSTICS.items()]
    float_kernel()  # compile (or load) the model kernel once here, not in every worker at the same time
    results = []
    bar = None
    if progress:
        from tqdm import tqdm  # progress bar only

        bar = tqdm(total=len(todo), desc="Chapter 5", unit="run", file=sys.stderr)

    def finished(r: dict[str, Any]) -> None:
        results.append(r)
        if bar is not None:
            bar.set_postfix_str(f"{r['controller']} {r['case']}: {r['status']}", refresh=False)
            bar.update(1)

    if jobs <= 1:
        for job in todo:
            if bar is not None:
                bar.set_postfix_str(f"running {job['controller']} {job['case']}")
            finished(_run_one(job))
    else:
        ctx = multiprocessing.get_context("spawn")  # pydrake objects do not fork/pickle: fresh workers
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = [pool.submit(_run_one, job) for job in todo]
            if bar is not None:
                first = ", ".join(f"{j['controller']} {j['case']}" for j in todo[:jobs])
                bar.set_postfix_str(f"running {first}")
            for future in concurrent.futures.as_completed(futures):
                finished(future.result())
        order = {(j["controller"], j["case"]): i for i, j in enumerate(todo)}
        results.sort(key=lambda r: order[(r["controller"], r["case"])])
    if bar is not None:
        bar.close()
    return results


def tables(results: list[dict[str, Any]]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """mse (rows: the 10 coordinates) and tv (rows: the 4 inputs); columns ``<controller>_<case>``."""
    mse, tv = {}, {}
    for r in results:
        if r["case"] not in CASES:
            continue
        col = f"{r['controller']}_{r['case']}"
        m = r["metrics"]
        mse[col] = [m.get(f"mse_{c}", np.nan) for c in COORDINATE_NAMES]
        tv[col] = [m.get(f"tv_{u}", np.nan) for u in INPUT_NAMES]
    return (pd.DataFrame(mse, index=list(COORDINATE_NAMES)), pd.DataFrame(tv, index=list(INPUT_NAMES)))


def check_claims(results: list[dict[str, Any]], mse: pd.DataFrame, tv: pd.DataFrame) -> list[dict[str, Any]]:
    """The qualitative claims of Sections 5.5 and 7, each with pass/fail and the numbers."""
    claims: list[dict[str, Any]] = []
    results = [r for r in results if r["case"] in CASES]
    by = {(r["controller"], r["case"]): r for r in results}

    def col(c, k="nominal"):
        return f"{c}_{k}"

    def add(claim, ok, numbers):
        claims.append({"claim": claim, "pass": bool(ok), "numbers": numbers})

    have = all((c, "nominal") in by and by[(c, "nominal")]["status"] == "ok" for c in CONTROLLERS)
    if have:
        for u in ("f_r", "f_l"):
            a, b, c = (tv.loc[u, col(k)] for k in CONTROLLERS)
            add(f"both MPCs have lower TV than LQR on {u}", b < a and c < a, f"LQR {a:.4g}, I-SSMPC {b:.4g}, NI-SSMPC {c:.4g}")
        for u in INPUT_NAMES:
            vals = {k: tv.loc[u, col(k)] for k in CONTROLLERS}
            best = min(vals, key=vals.get)
            add(f"I-SSMPC has the lowest TV on {u}", best == "i_ssmpc", ", ".join(f"{LABELS[k]} {v:.4g}" for k, v in vals.items()))
        for s in ("x", "y", "z"):
            a, b, c = (mse.loc[s, col(k)] for k in CONTROLLERS)
            add(f"both MPCs have lower MSE than LQR on {s}", b < a and c < a, f"LQR {a:.3g}, I-SSMPC {b:.3g}, NI-SSMPC {c:.3g}")
        pos = {k: float(mse.loc[["x", "y", "z"], col(k)].sum()) for k in CONTROLLERS}
        add("NI-SSMPC has the lowest position MSE (x + y + z)", min(pos, key=pos.get) == "ni_ssmpc",
            ", ".join(f"{LABELS[k]} {v:.3g}" for k, v in pos.items()))
        for s in ("gamma_1", "gamma_2"):
            a, b, c = (mse.loc[s, col(k)] for k in CONTROLLERS)
            add(f"LQR has lower MSE than both MPCs on {s}", a < b and a < c, f"LQR {a:.3g}, I-SSMPC {b:.3g}, NI-SSMPC {c:.3g}")
        for k in ("i_ssmpc", "ni_ssmpc"):
            m = by[(k, "nominal")]["metrics"]
            rms = m.get("position_rmse_m", np.nan)
            add(f"{LABELS[k]} tracks the circle (position RMSE below 0.1 m)", rms < 0.1, f"RMSE {rms:.3g} m")
    else:
        add("nominal runs completed", False, "; ".join(f"{LABELS[c]}: {by.get((c, 'nominal'), {}).get('status', 'missing')} "
                                                       f"{by.get((c, 'nominal'), {}).get('reason', '')}" for c in CONTROLLERS))
    viol = {f"{r['controller']}_{r['case']}": r["metrics"].get("input_violation_max", np.nan) for r in results}
    add("no applied input leaves its bounds (all runs)", all(v == 0 for v in viol.values()),
        ", ".join(f"{k} {v:.3g}" for k, v in viol.items()))
    unc = [r for r in results if r["case"] != "nominal"]
    if unc:
        add("all ±30 % runs stay bounded", all(r["status"] == "ok" for r in unc),
            ", ".join(f"{LABELS[r['controller']]} {r['case']}: {r['status']}" for r in unc))
    return claims


def write_report(out_dir: pathlib.Path, results, mse, tv, claims, wall: float, jobs: int) -> pathlib.Path:
    """report.md: runs, our Tables 5 and 6 beside the dissertation's with ratios, claims, figures."""
    lines = ["# Chapter 5 reproduction", "",
             f"{len(results)} closed-loop runs of {results[0]['duration'] if results else 0:g} s on `TiltrotorPlant` "
             f"(wall time {wall:.1f} s with {jobs} job(s)).", "",
             "Integral-state bound (±0.5, Section 4.3.4): not enforced (`controller.integral_limit: none`, the "
             "default); the anti-windup clamp reading is run beside it with `--diagnostics` (`*_integral_clamp`).", "",
             "| run | status | wall [s] | real-time factor | median solve [ms] | fallback steps |", "|---|---|---|---|---|---|"]
    for r in results:
        m = r["metrics"]
        rtf = r.get("simulated_s", 0) / r["wall_time_s"] if r.get("wall_time_s") else float("nan")
        solve = m.get("solve_time_median_s", float("nan")) * 1e3
        lines.append(f"| {LABELS[r['controller']]} {r['case']} | {r['status']} {r.get('reason', '')} | "
                     f"{r['wall_time_s']:.1f} | {rtf:.1f} | {solve:.3g} | {m.get('fallback_steps', 0)} |")

    def side_by_side(ours: pd.DataFrame, theirs: dict, title: str, fmt: str) -> list[str]:
        out = ["", f"## {title} (nominal case)", "",
               "| | " + " | ".join(f"{LABELS[c]} ours | {LABELS[c]} diss. | ratio" for c in CONTROLLERS) + " |",
               "|---|" + "---|" * (3 * len(CONTROLLERS))]
        for row in ours.index:
            cells = []
            for c in CONTROLLERS:
                v = ours.loc[row, f"{c}_nominal"] if f"{c}_nominal" in ours else float("nan")
                d = theirs[row][c]
                cells += [format(v, fmt), format(d, fmt), f"{v / d:.2f}" if d else "–"]
            out.append(f"| {row} | " + " | ".join(cells) + " |")
        return out

    lines += side_by_side(tv, TABLE_5, "Table 5: total variation of the inputs", ".4g")
    lines += ["", "The dissertation does not state the unit of Table 5; its model works in mN. Ours is in N and N·m, "
              "summed over the 12 ms control samples."]
    lines += side_by_side(mse, TABLE_6, "Table 6: MSE of the error states [m², rad²]", ".3g")
    lines += ["", "## Uncertainty cases (±30 % on masses and inertias of the simulated plant)", "",
              "MSE:", "", mse.to_markdown(floatfmt=".3g") if hasattr(mse, "to_markdown") else mse.to_string(), "",
              "TV:", "", tv.to_markdown(floatfmt=".4g") if hasattr(tv, "to_markdown") else tv.to_string()]
    diag = [r for r in results if r["case"] in DIAGNOSTICS]
    if diag:
        lqr = next((r for r in results if r["controller"] == "lqr" and r["case"] == "nominal"), None)
        rows = ([lqr] if lqr else []) + diag
        lines += ["", "## Diagnostics (nominal case): what changes the MPC results", "",
                  "| run | MSE x | MSE y | MSE z | TV f_r | TV f_l | TV τ_r | TV τ_l |", "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            m = r["metrics"]
            label = "LQR (reference)" if r is lqr else r["case"]
            lines.append(f"| {label} | " + " | ".join(f"{m.get(k, float('nan')):.3g}" for k in
                         ("mse_x", "mse_y", "mse_z", "tv_f_r", "tv_f_l", "tv_tau_r", "tv_tau_l")) + " |")
        lines += ["", "`*_integral_clamp`: the ±0.5 bound on the integral states (Section 4.3.4) enforced as an "
                  "anti-windup clamp (the default runs do not enforce it); "
                  "`ni_ssmpc_riccati_M5`: terminal weight = LQR cost-to-go and M = N = 5; `..._unconstrained`: "
                  "also without state constraints, which must reproduce the LQR run (Section 5.5)."]
    lines += ["", "## Qualitative claims of Sections 5.5 and 7", "", "| claim | result | numbers |", "|---|---|---|"]
    for c in claims:
        lines.append(f"| {c['claim']} | {'PASS' if c['pass'] else 'FAIL'} | {c['numbers']} |")
    failed = [c for c in claims if not c["pass"]]
    lines += ["", f"{len(claims) - len(failed)} of {len(claims)} claims reproduce."]
    if failed:
        lines += ["Claims that do not reproduce are reported as measured; the controllers were not re-tuned to make them pass."]
    figs = sorted(p.name for p in (out_dir / "figures").glob("*.png")) if (out_dir / "figures").exists() else []
    if figs:
        lines += ["", "## Figures", ""] + [f"![{f}](figures/{f})" for f in figs]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def write_figures(out_dir: pathlib.Path, results: list[dict[str, Any]]) -> None:
    """Figures 9–20 style: each MPC against the LQR (nominal), and each controller across ±30 %."""
    from tiltrotor_drake.experiments.plotting import save_run_figures  # matplotlib: heavy, figures only

    frames = {(r["controller"], r["case"]): pd.read_parquet(r["frame"]) for r in results if r.get("frame")}
    fig_dir = out_dir / "figures"
    for mpc in ("i_ssmpc", "ni_ssmpc"):
        runs = {LABELS[k]: frames[(k, "nominal")] for k in ("lqr", mpc) if (k, "nominal") in frames}
        if len(runs) == 2:
            save_run_figures(runs, fig_dir, prefix=f"nominal_{mpc}_vs_lqr")
    for c in ("i_ssmpc", "ni_ssmpc"):
        runs = {k: frames[(c, k)] for k in CASES if (c, k) in frames}
        if len(runs) > 1:
            save_run_figures(runs, fig_dir, prefix=f"uncertainty_{c}")


def cli_main(argv: list[str] | None = None) -> int:
    """``tiltrotor reproduce [--out DIR] [--jobs N] [--qp-solver NAME] [--duration S]``."""
    parser = ArgumentParser(prog="tiltrotor reproduce", description=__doc__.splitlines()[0].replace("``", ""))
    parser.add_argument("--out", default=None, help="output directory (default: a new temporary directory)")
    parser.add_argument("--jobs", type=positive_int, default=2, help="runs in parallel (default 2)")
    parser.add_argument("--qp-solver", default=None, help="MPC QP backend: clarabel (default), osqp, daqp")
    parser.add_argument("--duration", type=positive_float, default=100.0, help="simulated seconds per run (default 100)")
    parser.add_argument("--diagnostics", action="store_true",
                        help="also run the nominal MPC variants that explain the claims (integral bound, terminal weight)")
    parser.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="do not show the progress bar")
    args = parser.parse_args(argv)
    overrides = []
    if args.qp_solver:
        _parse_enum(QpBackend, args.qp_solver, "--qp-solver")
        overrides.append(f"controller.qp_solver={args.qp_solver}")
    if args.out:
        check_output_dir(args.out)
    out_dir = pathlib.Path(args.out) if args.out else pathlib.Path(tempfile.mkdtemp(prefix="tiltrotor_reproduce_"))
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = run_protocol(out_dir, jobs=args.jobs, duration=args.duration, overrides=overrides,
                           progress=not args.no_progress, diagnostics=args.diagnostics)
    wall = time.perf_counter() - t0
    mse, tv = tables(results)
    mse.to_csv(out_dir / "mse.csv")
    tv.to_csv(out_dir / "tv.csv")
    claims = check_claims(results, mse, tv)
    if not args.no_figures:
        write_figures(out_dir, results)
    report = write_report(out_dir, results, mse, tv, claims, wall, args.jobs)
    (out_dir / "runs.json").write_text(json.dumps([{k: v for k, v in r.items() if k != "metrics"} | {"metrics": r["metrics"]}
                                                   for r in results], indent=2, default=float))
    passed = sum(c["pass"] for c in claims)
    print(f"Chapter 5 protocol: {len(results)} runs in {wall:.1f} s; {passed}/{len(claims)} claims reproduce; report: {report}")
    for c in claims:
        print(f"  [{'PASS' if c['pass'] else 'FAIL'}] {c['claim']}: {c['numbers']}")
    return 0 if all(r["status"] != "failed" for r in results) else 1
