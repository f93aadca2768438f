"""``tiltrotor reproduce``: the Chapter 5 protocol end to end, beside the dissertation's Tables 5 and 6.

Twelve runs — {LQR (Appendix A.2), LQR (Riccati), I-SSMPC, NI-SSMPC} × {nominal, +30 %,
−30 %} — on the embedded default scenarios (:func:`tiltrotor_drake.experiments.scenarios.chapter5_scenario`,
identical to ``diagrams/ch5_*.yaml``), and (by default) the nominal diagnostic runs that
measure why a claim differs. Then ``mse.csv``, ``tv.csv``, ``report.md`` and figures in
the style of Figures 9–20.

Two baselines. The dissertation's LQR is the gain printed in Appendix A.2 (shipped as
package data, :func:`tiltrotor_drake.control.lqr.appendix_a2_gain`); the project's own LQR is
the Riccati design for the printed weights (4.43–4.45), which is 4.6× smaller and much
smoother. Every claim that involves "the LQR" is checked against A.2, with the Riccati
LQR shown beside it.

Each qualitative claim of Sections 5.5 and 7 ends in one verdict:

* **reproduced** — holds with both LQRs (or involves no LQR);
* **reproduced with the dissertation's LQR** — holds with A.2, not with the Riccati LQR;
* **not reproducible on this model** — a physical fact of the model forbids it, computed
  here: the load-angle claim against the γ *static floor* (:func:`static_mse_floor`);
* **differs** — does not hold; the report gives the measured cause (ties, the diagnostic
  runs that do or do not flip it, the ratios to the dissertation's tables).

Values within 1 % of each other are a tie, and a tie is not "lower".

The work is done by :mod:`tiltrotor_drake.experiments.protocol`, one module per job: the
dissertation's tables, the runs, the static floor, the claims (a table of claim records,
:data:`CLAIMS`), the figures, the report and the command line. This module gathers their
public names.
"""

from tiltrotor_drake.experiments.protocol.claims import (
    CLAIMS,
    RANKINGS,
    TIE,
    VERDICTS,
    Evidence,
    Ranking,
    check_claims,
    is_tie,
    judge_ranking,
    summary_line,
)
from tiltrotor_drake.experiments.protocol.cli import cli_main
from tiltrotor_drake.experiments.protocol.dissertation import (
    CONTROLLERS,
    LABELS,
    MSE_UNITS,
    TABLE_5,
    TABLE_6,
    TV_UNITS,
)
from tiltrotor_drake.experiments.protocol.figures import (
    FigureQueue,
    figure_tasks,
    ready_figure_tasks,
    render_figure,
    write_figures,
)
from tiltrotor_drake.experiments.protocol.floor import protocol_floor, settled_curve, static_mse_floor, static_settled
from tiltrotor_drake.experiments.protocol.report import protocol_context, run_label, write_report
from tiltrotor_drake.experiments.protocol.runs import (
    BASELINES,
    CASE_LABELS,
    CASES,
    RUN_LABELS,
    RUN_SETUP,
    RUNS,
    diagnostic_runs,
    protocol_jobs,
    run_protocol,
    tables,
    worker_pool,
)

__all__ = [
    "BASELINES", "CASES", "CASE_LABELS", "CLAIMS", "CONTROLLERS", "LABELS", "MSE_UNITS", "RANKINGS", "RUNS",
    "RUN_LABELS", "RUN_SETUP", "TABLE_5", "TABLE_6", "TIE", "TV_UNITS", "VERDICTS",
    "Evidence", "FigureQueue", "Ranking",
    "check_claims", "cli_main", "diagnostic_runs", "figure_tasks", "is_tie", "judge_ranking", "protocol_context",
    "protocol_floor", "protocol_jobs", "ready_figure_tasks", "render_figure", "run_label", "run_protocol",
    "settled_curve", "static_mse_floor", "static_settled", "summary_line", "tables", "worker_pool",
    "write_figures", "write_report",
]
