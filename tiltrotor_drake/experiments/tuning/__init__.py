"""``tiltrotor tune``: a multi-objective Optuna study of the MPC's weights, horizons and governor bounds.

:mod:`.spec` (the YAML specification and its designs), :mod:`.objectives` (a trial's objectives and
constraints), :mod:`.study` (the study, its trials flown on Dask, resuming), :mod:`.outputs`
(``trials.parquet``, ``pareto.png``, ``best.yaml``), :mod:`.cli` (the command). See docs/tuning.md.
"""

from tiltrotor_drake.experiments.tuning.spec import OBJECTIVES, TuningSpec, load_tuning_spec, spec_from_dict
from tiltrotor_drake.experiments.tuning.study import run_study

__all__ = ["OBJECTIVES", "TuningSpec", "load_tuning_spec", "run_study", "spec_from_dict"]
