"""The sensor study (docs/sensors.md: MSE vs packet loss and camera rate): cell scenarios, medians, table."""

import numpy as np
import pandas as pd
import pytest

from tiltrotor_drake.experiments.scenarios import scenario_from_dict
from tiltrotor_drake.experiments.sensor_study import markdown_table, run_study, study_base, summarize


def test_cell_scenario_has_the_cell_loss_and_camera_rate():
    base = study_base(duration=3.0, camera_rate_hz=12.5, loss_probability=0.07)
    s = scenario_from_dict(base)
    assert s.sensors.enabled and s.link.enabled and s.qp_solver().value == "daqp"
    assert s.sensors.camera.rate_hz == 12.5 and s.link.loss_probability == 0.07 and s.duration == 3.0
    assert len(s.disturbances.steps) == 10  # Table 4


def _rows():
    rows = []
    for controller in ("lqr", "ni_ssmpc"):
        for seed, (pos, load, status) in enumerate([(1.0, 0.1, "ok"), (3.0, 0.3, "ok"), (2.0, 0.2, "ok"),
                                                    (50.0, 9.0, "diverged")]):
            k = 1.0 if controller == "lqr" else 10.0
            rows.append({"controller": controller, "loss_probability": 0.2, "camera_rate_hz": 10.0, "sample": seed,
                         "status": status if controller == "lqr" else "ok", "position_mse": k * pos, "load_mse": k * load})
    return pd.DataFrame(rows)


def test_summary_is_the_median_over_the_seeds_that_ran_to_the_end():
    summary = summarize(_rows()).set_index("controller")
    lqr, ni = summary.loc["lqr"], summary.loc["ni_ssmpc"]
    assert (lqr["seeds"], lqr["ok"]) == (4, 3) and (ni["seeds"], ni["ok"]) == (4, 4)
    assert lqr["position_mse_median"] == pytest.approx(2.0) and lqr["load_mse_median"] == pytest.approx(0.2)
    assert ni["position_mse_median"] == pytest.approx(np.median([10, 30, 20, 500]))
    assert lqr["position_mse_p90"] == pytest.approx(np.quantile([1.0, 3.0, 2.0], 0.9))
    table = markdown_table(summarize(_rows()))
    assert "| 20% | 10 Hz | 2 (3/4 ok) | 0.2 | 25 | 2.5 |" in table


@pytest.mark.slow
def test_run_study_one_small_cell(tmp_path):
    rows = run_study(tmp_path, samples=1, duration=0.3, workers=1, loss_rates=(0.3,), camera_rates=(10.0,),
                     controllers=("lqr",))
    assert len(rows) == 1 and rows["status"].iloc[0] == "ok"
    assert rows["loss_probability"].iloc[0] == 0.3 and rows["camera_rate_hz"].iloc[0] == 10.0
    r = rows.iloc[0]
    assert r["position_mse"] == pytest.approx(r["m:mse_x"] + r["m:mse_y"] + r["m:mse_z"], rel=1e-15)
    assert (tmp_path / "loss0.3_cam10" / "results.parquet").exists()
