"""``tiltrotor envelope``: fly the envelope a user flies, for the three controllers.

A fixed grid of cases (:func:`envelope_cases`), each run for LQR, I-SSMPC and NI-SSMPC
through the sweep machinery (:func:`tiltrotor_drake.experiments.sweep.run_cases`, Dask, resumable):

* headings: hover at ψ_r ∈ {0, ±1, ±3} rad started on the reference with a 1 N step on x
  at 1 s; a 0 → 2.5 rad heading turn in 10 s; a helix facing its velocity;
* initial offsets {0.5, 1, 2} m (horizontal, diagonal), initial speeds {1, 2.5} m/s, a load
  swing of 0.5 rad, and 2 m off with the load 0.5 rad off vertical (hover at ψ_r = 0);
* plants: the Chapter 5 circle with the Table 4 steps (100 s) on the nominal, ±30 %,
  load mass +50 % and cable length ±20 % plants; a hover with all ten Table 4 steps at
  t = 0 on the −30 % plant (the load swings outside the ±30° box).

``envelope.csv`` has one row per case and controller (status, reason, position RMSE,
final error, max load swing, whether it succeeded); ``envelope.md`` the success matrix and the
cases where an MPC's RMSE is above the LQR's, which flies the MPCs' fallback law (:func:`above_lqr`).
A case succeeds when the run completes, ends within :data:`FINAL_ERROR_M` of the
reference and, when it starts on the reference, tracks it with a position RMSE below its
limit (:data:`RMSE_M`; :data:`STEP_RMSE_M` for the hovers with a step disturbance).
"""

from __future__ import annotations

import math
import pathlib
import sys
import tempfile
import time
from typing import Any

import numpy as np
import pandas as pd

from tiltrotor_drake.errors import ArgumentParser, positive_float, positive_int
from tiltrotor_drake.experiments.outputs import check_output_dir
from tiltrotor_drake.experiments.reproduce import CONTROLLERS, LABELS

#: Success thresholds: final distance to the reference [m] and position RMSE [m] of the cases
#: that start on the reference (the Chapter 5 protocol's 0.05 m), and of the hovers that take
#: a 1 N step (its transient alone is several cm).
FINAL_ERROR_M: float = 0.05
RMSE_M: float = 0.05
STEP_RMSE_M: float = 0.1
#: Hover point of the hover cases [m] and their duration [s].
HOVER: tuple[float, float, float] = (0.0, 0.0, 1.5)
HOVER_DURATION: float = 10.0


def _initial(position, yaw: float = 0.0, velocity=(0.0, 0.0, 0.0), load=(0.0, 0.0), yaw_rate: float = 0.0
             ) -> dict[str, Any]:
    """``initial`` at the hover equilibrium of the scenario's own vehicle, at ``position`` [m], heading ``yaw``
    [rad], ``velocity`` [m/s], the load ``load`` [rad] off its equilibrium, yaw rate ``yaw_rate`` [rad/s]."""
    return {"position": [float(v) for v in position], "at_equilibrium": True, "yaw": float(yaw),
            "velocity": [float(v) for v in velocity], "load_offset": [float(v) for v in load],
            "yaw_rate": float(yaw_rate)}


def _hover(name: str, group: str, yaw: float = 0.0, offset: float = 0.0, velocity=(0.0, 0.0, 0.0),
           load=(0.0, 0.0), step: bool = False, duration: float = HOVER_DURATION) -> dict[str, Any]:
    p0 = np.array(HOVER) + offset / math.sqrt(2.0) * np.array([1.0, 1.0, 0.0])
    scenario = {
        "duration": duration,
        "trajectory": {"hover": {"position": list(HOVER), "yaw": yaw}},
        "initial": _initial(p0, yaw, velocity, load),
    }
    if step:
        scenario["disturbances"] = {"steps": [{"dof": "x", "value": 1.0, "time": 1.0}]}
    on_reference = offset == 0.0 and not any(velocity) and not any(load)
    limit = (STEP_RMSE_M if step else RMSE_M) if on_reference else math.nan
    return {"name": name, "group": group, "scenario": scenario, "rmse_limit": limit}


def envelope_cases(duration_scale: float = 1.0) -> list[dict[str, Any]]:
    """The grid: dicts with ``name``, ``group``, ``scenario`` (a partial scenario dict) and
    ``rmse_limit`` [m] (NaN for the cases that start off the reference). ``duration_scale`` shortens every run (tests, quick looks)."""
    from tiltrotor_drake.experiments.scenarios import chapter5_scenario

    d = HOVER_DURATION * duration_scale
    cases = [_hover(f"heading {y:+g} rad, 1 N x step", "heading", yaw=y, step=True, duration=d)
             for y in (0.0, 1.0, -1.0, 3.0, -3.0)]
    w = 2.0 * math.pi / 30.0
    cases.append({"name": "heading turn 0 → 2.5 rad in 10 s", "group": "heading", "rmse_limit": RMSE_M, "scenario": {
        "duration": 12.0 * duration_scale,
        "trajectory": {"waypoints": {"points": [list(HOVER), list(HOVER)], "durations": [10.0], "yaws": [0.0, 2.5]}},
        "initial": _initial(HOVER)}})
    cases.append({"name": "helix facing its velocity", "group": "heading", "rmse_limit": RMSE_M, "scenario": {
        "duration": 20.0 * duration_scale,
        "trajectory": {"helix": {"radius": 1.5, "period": 30.0, "z0": 1.0, "climb_rate": 0.05, "face_velocity": True}},
        "initial": _initial((1.5, 0.0, 1.0), math.pi / 2, (0.0, 1.5 * w, 0.05), yaw_rate=w)}})
    cases += [_hover(f"start {o:g} m off", "initial error", offset=o, duration=d) for o in (0.5, 1.0, 2.0)]
    cases += [_hover(f"start at {v:g} m/s", "initial error", velocity=(v, 0.0, 0.0), duration=d) for v in (1.0, 2.5)]
    cases.append(_hover("load swing 0.5 rad", "initial error", load=(0.5, 0.0), duration=d))
    cases.append(_hover("2 m off, load 0.5 rad", "initial error", offset=2.0, load=(0.5, 0.0), duration=d))
    plants = {"nominal": {}, "+30 %": {"mass_scale": 1.3, "inertia_scale": 1.3, "load_mass_scale": 1.3},
              "−30 %": {"mass_scale": 0.7, "inertia_scale": 0.7, "load_mass_scale": 0.7},
              "load mass +50 %": {"load_mass_scale": 1.5}, "cable +20 %": {"cable_length_scale": 1.2},
              "cable −20 %": {"cable_length_scale": 0.8}}
    for label, scales in plants.items():
        base = chapter5_scenario("lqr", 0.0, 100.0 * duration_scale).to_dict()
        scenario = {k: base[k] for k in ("duration", "trajectory", "initial", "disturbances")}
        scenario["uncertainty"] = scales
        cases.append({"name": f"circle, {label} plant", "group": "plant", "scenario": scenario, "rmse_limit": RMSE_M})
    # Every Table 4 step at t = 0 on the −30 % plant, hovering: the load swings past the ±30° box
    # (≈ 0.8 rad); succeeds when the run survives and ends near the hover point (no RMSE limit:
    # the 0.6–0.9 m transient is the plant's).
    base = chapter5_scenario("lqr", -0.3, d).to_dict()
    cases.append({"name": "hover, all Table 4 steps at 0 s, −30 % plant", "group": "plant", "rmse_limit": math.nan,
                  "scenario": {"duration": d, "trajectory": {"hover": {"position": list(HOVER)}},
                               "initial": _initial(HOVER), "uncertainty": base["uncertainty"],
                               "disturbances": {"steps": [dict(st, time=0.0) for st in base["disturbances"]["steps"]]}}})
    return cases


def make_envelope_cases(duration_scale: float = 1.0, qp_solver: str = "daqp",
                        controllers: tuple[str, ...] = CONTROLLERS, overrides: list[str] | None = None,
                        wall_time_limit: float = 600.0) -> list[dict[str, Any]]:
    """The grid as case dicts for :func:`tiltrotor_drake.experiments.sweep.run_cases` (one per case and controller)."""
    from tiltrotor_drake.experiments.scenarios import apply_overrides, scenario_from_dict

    out = []
    for i, case in enumerate(envelope_cases(duration_scale)):
        for controller in controllers:
            scenario = apply_overrides(dict(case["scenario"], name=f"envelope_{i:02d}_{controller}",
                                            controller={"kind": controller, "qp_solver": qp_solver}), overrides)
            scenario_from_dict(scenario)  # a bad grid fails before anything runs
            out.append({"case_id": f"{i:02d}_{controller}", "sample": i, "controller": controller,
                        "values": {"case": case["name"], "group": case["group"],
                                   "rmse_limit": float(case["rmse_limit"])},
                        "scenario": scenario, "wall_time_limit": wall_time_limit})
    return out


def summarize(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per case and controller: status, reason, RMSE, final error, max load swing, success."""
    rows = []
    for _, r in frame.sort_values("case_id").iterrows():
        rmse = r.get("m:position_rmse_m", math.nan)
        final = r.get("m:final_position_error_m", math.nan)
        limit = r.get("in:rmse_limit", math.nan)
        ok = r["status"] == "ok" and final <= FINAL_ERROR_M and (math.isnan(limit) or rmse <= limit)
        rows.append({"case": r["in:case"], "group": r["in:group"], "controller": r["controller"],
                     "status": r["status"], "reason": r.get("reason", ""), "position_rmse_m": rmse,
                     "final_error_m": final, "max_load_swing_rad": r.get("m:max_load_swing_rad", math.nan),
                     "input_violation_max": r.get("m:input_violation_max", math.nan), "success": bool(ok),
                     "sample": int(r["sample"])})
    return pd.DataFrame(rows)


def success_matrix(table: pd.DataFrame) -> str:
    """The Markdown success matrix: one row per case, one column per controller."""
    lines = ["| case | " + " | ".join(LABELS[c] for c in CONTROLLERS) + " |", "|---|" + "---|" * len(CONTROLLERS)]
    for _, group in table.sort_values("sample").groupby("sample", sort=True):
        cells = []
        for c in CONTROLLERS:
            row = group[group["controller"] == c]
            if not len(row):
                cells.append("–")
                continue
            r = row.iloc[0]
            if r["status"] != "ok":
                cells.append(f"✗ {r['status']}")
            else:
                mark = "✓" if r["success"] else "✗"
                cells.append(f"{mark} {r['position_rmse_m']:.3f} / {r['final_error_m']:.3f}")
        lines.append(f"| {group.iloc[0]['case']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def above_lqr(table: pd.DataFrame) -> pd.DataFrame:
    """The completed cases where an MPC's position RMSE is above the LQR's: one row per case and MPC
    (``case``, ``controller``, ``position_rmse_m``, ``lqr_rmse_m``, ``ratio``), in grid order.

    The LQR column flies the MPCs' own fallback law ũ = −K·x̃ (the same Riccati gain as
    ``MpcDesign.lqr_gain``), so these are the cases where an MPC is worse than its fallback. Measured
    cause on the default grid (docs/envelope_gap/README.md): the I-SSMPC's N = 5, M = 1 horizon with the LMI's
    terminal weight (L ⪰ the Riccati solution, up to 33× along some directions), not its constraints.
    """
    rows = []
    ok = table[table.status == "ok"]
    for _, group in ok.sort_values("sample").groupby("sample", sort=True):
        lqr = group[group.controller == "lqr"]
        if not len(lqr):
            continue
        base = float(lqr.iloc[0]["position_rmse_m"])
        for _, r in group[group.controller != "lqr"].iterrows():
            if r["position_rmse_m"] > base:
                rows.append({"case": r["case"], "controller": r["controller"], "position_rmse_m": r["position_rmse_m"],
                             "lqr_rmse_m": base, "ratio": r["position_rmse_m"] / base})
    return pd.DataFrame(rows, columns=["case", "controller", "position_rmse_m", "lqr_rmse_m", "ratio"])


def above_lqr_text(table: pd.DataFrame) -> str:
    """The Markdown section of :func:`above_lqr` (one line per controller with no such case)."""
    above = above_lqr(table)
    lines = ["## Where an MPC's position RMSE is above the LQR's (its own fallback law)", ""]
    for c in CONTROLLERS:
        if c == "lqr" or not (table.controller == c).any():
            continue
        rows = above[above.controller == c]
        n = int(((table.controller == c) & (table.status == "ok")).sum())
        worst = rows.loc[(rows.position_rmse_m - rows.lqr_rmse_m).idxmax()] if len(rows) else None
        lines.append(f"{LABELS[c]}: {len(rows)} of {n} completed cases" + (
            f"; largest excess {1e3 * (worst.position_rmse_m - worst.lqr_rmse_m):.2f} mm ({worst.case}), "
            f"largest ratio {rows.ratio.max():.3f}." if worst is not None else "."))
    if len(above):
        lines += ["", "| case | controller | RMSE [m] | LQR RMSE [m] | ratio |", "|---|---|---|---|---|"]
        lines += [f"| {r.case} | {LABELS[r.controller]} | {r.position_rmse_m:.5f} | {r.lqr_rmse_m:.5f} | {r.ratio:.3f} |"
                  for r in above.itertuples()]
    return "\n".join(lines)


def write_report(table: pd.DataFrame, out_dir: pathlib.Path, note: str = "") -> pathlib.Path:
    """envelope.md: the success matrix, the success count per controller and the cases where an MPC's
    RMSE is above the LQR's (:func:`above_lqr`)."""
    counts = ", ".join(f"{LABELS[c]} {int(table[table.controller == c].success.sum())}/{int((table.controller == c).sum())}"
                       for c in CONTROLLERS if (table.controller == c).any())
    text = ["# Flight envelope", "", note, "",
            f"Cells: ✓/✗ position RMSE [m] / final error [m]. Success: the run completes, ends within "
            f"{FINAL_ERROR_M} m of the reference and, when it starts on the reference, its position RMSE "
            f"is below {RMSE_M} m ({STEP_RMSE_M} m with the 1 N step).", "", success_matrix(table), "", f"Successes: {counts}.",
            "", above_lqr_text(table)]
    path = out_dir / "envelope.md"
    path.write_text("\n".join(text) + "\n")
    return path


def run_envelope(out_dir: str | pathlib.Path, jobs: int = 2, duration_scale: float = 1.0,
                 overrides: list[str] | None = None, progress: bool = True,
                 controllers: tuple[str, ...] = CONTROLLERS) -> pd.DataFrame:
    """Run the grid on Dask into ``out_dir`` (resumable); write envelope.csv and envelope.md."""
    from tiltrotor_drake.experiments.sweep import run_cases

    out_dir = pathlib.Path(out_dir)
    cases = make_envelope_cases(duration_scale, overrides=overrides, controllers=controllers)
    frame = run_cases(cases, out_dir, "envelope", workers=jobs, progress=progress)
    table = summarize(frame)
    table.drop(columns="sample").to_csv(out_dir / "envelope.csv", index=False)
    note = f"{len(cases) // len(controllers)} cases × {len(controllers)} controllers, DAQP QPs"
    if duration_scale != 1.0:
        note += f", every duration scaled by {duration_scale:g}"
    if overrides:
        note += f", overrides {overrides}"
    write_report(table, out_dir, note + ".")
    return table


def cli_main(argv: list[str] | None = None) -> int:
    """``tiltrotor envelope [--out DIR] [--jobs N] [--duration-scale S] [--set KEY=VALUE]``."""
    parser = ArgumentParser(
        prog="tiltrotor envelope",
        description="Fly a fixed grid of headings, initial errors and plants for LQR, I-SSMPC and NI-SSMPC "
                    "on Dask; write envelope.csv (one row per case) and envelope.md (the success matrix).")
    parser.add_argument("--out", default=None, help="output directory (default: a new temporary directory)")
    parser.add_argument("--jobs", type=positive_int, default=2, help="Dask worker processes (default 2)")
    parser.add_argument("--duration-scale", type=positive_float, default=1.0, help="scale every run's duration (quick looks)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a field of every case, e.g. --set controller.integral_limit=anti_windup")
    parser.add_argument("--no-progress", action="store_true", help="do not show the progress bar on stderr")
    args = parser.parse_args(argv)
    if args.out:
        check_output_dir(args.out)
    out = pathlib.Path(args.out) if args.out else pathlib.Path(tempfile.mkdtemp(prefix="tiltrotor_envelope_"))
    t0 = time.perf_counter()
    try:
        table = run_envelope(out, args.jobs, args.duration_scale, args.overrides, not args.no_progress)
    except ValueError as err:
        print(f"tiltrotor envelope: {err}", file=sys.stderr)
        return 2
    print(success_matrix(table))
    print(f"{len(table)} runs in {time.perf_counter() - t0:.0f} s; {int(table.success.sum())} succeed; "
          f"wrote {out / 'envelope.csv'} and {out / 'envelope.md'}")
    return 0
