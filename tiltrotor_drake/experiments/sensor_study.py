"""Position and load MSE of each controller with sensors, estimator and a lossy link in the loop.

``python -m tiltrotor_drake.experiments.sensor_study --out DIR`` runs, for every packet-loss rate and
camera frame rate, one Monte-Carlo sweep (:mod:`tiltrotor_drake.experiments.sweep`) of the Chapter 5
circle with Table 4 disturbances over ``duration`` s: ``samples`` seeds (each seed draws
new sensor noise, gyro biases and packet losses) × the three controllers, and writes
``DIR/table.md`` and ``DIR/table.csv``: the median over seeds of the position MSE
(x, y, z summed) [m²] and the load MSE (γ₁, γ₂ summed) [rad²], and how many seeds ran to
the end. The link loses packets in both directions (Bernoulli) with a 3 ms timeout.
"""

from __future__ import annotations

import argparse
import pathlib
import time
from collections.abc import Sequence

import pandas as pd

from tiltrotor_drake.experiments.scenarios import chapter5_scenario
from tiltrotor_drake.experiments.sweep import run_sweep, spec_from_dict

CONTROLLERS: tuple[str, ...] = ("lqr", "i_ssmpc", "ni_ssmpc")


def study_base(duration: float, camera_rate_hz: float, loss_probability: float) -> dict:
    """The base scenario dict of one cell: Chapter 5 with sensors, estimator and link (DAQP backend)."""
    base = chapter5_scenario("lqr", duration=duration).to_dict()
    base["controller"]["qp_solver"] = "daqp"
    base["sensors"]["enabled"] = True
    base["sensors"]["camera"]["rate_hz"] = float(camera_rate_hz)
    base["link"]["enabled"] = True
    base["link"]["loss_probability"] = float(loss_probability)
    return base


def run_study(
    out_dir: str | pathlib.Path, samples: int = 20, duration: float = 20.0, workers: int = 2,
    loss_rates: Sequence[float] = (0.0, 0.05, 0.2), camera_rates: Sequence[float] = (30.0, 10.0),
    controllers: Sequence[str] = CONTROLLERS, seed: int = 8,
) -> pd.DataFrame:
    """Run every cell's sweep (resuming finished cases) and return one row per case with its cell."""
    out = pathlib.Path(out_dir)
    frames = []
    for loss in loss_rates:
        for camera in camera_rates:
            name = f"loss{loss:g}_cam{camera:g}"
            data = {"name": name, "controllers": list(controllers), "samples": samples, "seed": seed,
                    "base_scenario": study_base(duration, camera, loss), "wall_time_limit": 600.0}
            spec, base = spec_from_dict(data)
            t0 = time.perf_counter()
            frame = run_sweep(spec, base, out / name, workers=workers, progress=False)
            frame = frame.assign(loss_probability=loss, camera_rate_hz=camera, cell_wall_s=time.perf_counter() - t0)
            frames.append(frame)
    rows = pd.concat(frames, ignore_index=True)
    rows["position_mse"] = rows[["m:mse_x", "m:mse_y", "m:mse_z"]].sum(axis=1)
    rows["load_mse"] = rows[["m:mse_gamma_1", "m:mse_gamma_2"]].sum(axis=1)
    return rows


def summarize(rows: pd.DataFrame) -> pd.DataFrame:
    """Median position and load MSE over the seeds that ran to the end, per controller and cell."""
    out = []
    for (controller, loss, camera), group in rows.groupby(["controller", "loss_probability", "camera_rate_hz"]):
        ok = group[group["status"] == "ok"]
        out.append({"controller": controller, "loss_probability": loss, "camera_rate_hz": camera,
                    "seeds": len(group), "ok": len(ok),
                    "position_mse_median": ok["position_mse"].median() if len(ok) else float("nan"),
                    "load_mse_median": ok["load_mse"].median() if len(ok) else float("nan"),
                    "position_mse_p90": ok["position_mse"].quantile(0.9) if len(ok) else float("nan"),
                    "load_mse_p90": ok["load_mse"].quantile(0.9) if len(ok) else float("nan")})
    return pd.DataFrame(out)


def markdown_table(summary: pd.DataFrame) -> str:
    """One row per (loss, camera), one column pair per controller: median position / load MSE and ok seeds."""
    controllers = [c for c in CONTROLLERS if c in set(summary["controller"])]
    head = "| loss | camera | " + " | ".join(f"{c} pos MSE [m²] | {c} load MSE [rad²]" for c in controllers) + " |"
    sep = "|---|---|" + "---|---|" * len(controllers)
    lines = [head, sep]
    for (loss, camera), cell in summary.groupby(["loss_probability", "camera_rate_hz"], sort=False):
        parts = []
        for c in controllers:
            r = cell[cell["controller"] == c].iloc[0]
            mark = "" if r["ok"] == r["seeds"] else f" ({int(r['ok'])}/{int(r['seeds'])} ok)"
            parts.append(f"{r['position_mse_median']:.3g}{mark} | {r['load_mse_median']:.3g}")
        lines.append(f"| {loss:.0%} | {camera:g} Hz | " + " | ".join(parts) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tiltrotor_drake.experiments.sensor_study", description=__doc__.splitlines()[0].replace("``", ""))
    parser.add_argument("--out", required=True, help="output directory (resumes finished cases)")
    parser.add_argument("--samples", type=int, default=20, help="seeds per cell (default 20)")
    parser.add_argument("--duration", type=float, default=20.0, help="seconds of the Chapter 5 circle (default 20)")
    parser.add_argument("--workers", type=int, default=2, help="Dask worker processes (default 2)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    rows = run_study(args.out, samples=args.samples, duration=args.duration, workers=args.workers)
    summary = summarize(rows)
    out = pathlib.Path(args.out)
    rows.to_csv(out / "cases.csv", index=False)
    summary.to_csv(out / "table.csv", index=False)
    text = markdown_table(summary)
    (out / "table.md").write_text(text)
    print(text)
    print(f"{len(rows)} cases in {time.perf_counter() - t0:.0f} s wall")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
