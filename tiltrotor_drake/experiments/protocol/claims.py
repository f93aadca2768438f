"""The qualitative claims of Sections 5.5 and 7 as data (:data:`CLAIMS`), and their verdicts.

Each claim ends in one of :data:`VERDICTS`:

* **reproduced** — holds with both LQRs (or involves no LQR);
* **reproduced with the dissertation's LQR** — holds with Appendix A.2's gain, not with the Riccati LQR;
* **not reproducible on this model** — a physical fact of the model forbids it, computed
  here: the load-angle claim against the γ *static floor* (:func:`~.floor.static_mse_floor`);
* **differs** — does not hold; the reason gives the measured cause (ties, the diagnostic
  runs that do or do not flip it, the ratios to the dissertation's tables).

Values within :data:`TIE` (1 %) of each other are a tie, and a tie is not "lower".
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np
import pandas as pd

from tiltrotor_drake.experiments.protocol.dissertation import CONTROLLERS, LABELS, SYMBOL, TABLE_5, TABLE_6, TV_UNITS
from tiltrotor_drake.experiments.protocol.floor import protocol_floor
from tiltrotor_drake.experiments.protocol.runs import BASELINES, CASE_LABELS, CASES, RUN_LABELS, RUNS
from tiltrotor_drake.model.params import INPUT_NAMES

#: Relative difference under which two values are a tie.
TIE: float = 0.01
VERDICTS: tuple[str, ...] = ("reproduced", "reproduced with the dissertation's LQR",
                             "not reproducible on this model", "differs")


def _fmt(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.3g}"


def _percent(tie: float) -> str:
    return f"{tie * 100:g} %"


def is_tie(a: float, b: float, tie: float = TIE) -> bool:
    """True if a and b are within ``tie`` (relative to the larger magnitude) of each other."""
    scale = max(abs(a), abs(b))
    return scale == 0 or abs(a - b) <= tie * scale


def _compare(pairs: Sequence[tuple[str, str]], value: Callable[[str], float],
             tie: float = TIE) -> tuple[bool, list[str]]:
    """All ``smaller < larger`` pairs hold beyond a tie? And the pairs that do not (in words)."""
    broken = []
    for small, large in pairs:
        a, b = value(small), value(large)
        if not (math.isfinite(a) and math.isfinite(b)):
            broken.append(f"{RUN_LABELS.get(small, small)} or {RUN_LABELS.get(large, large)} missing")
        elif is_tie(a, b, tie):
            broken.append(f"{RUN_LABELS.get(small, small)} {_fmt(a)} ties {RUN_LABELS.get(large, large)} {_fmt(b)} "
                          f"(within {_percent(tie)})")
        elif a > b:
            broken.append(f"{RUN_LABELS.get(small, small)} {_fmt(a)} > {RUN_LABELS.get(large, large)} {_fmt(b)}")
    return not broken, broken


def _claim(text: str, verdict: str, numbers: str, reason: str = "") -> dict[str, Any]:
    return {"claim": text, "verdict": verdict, "pass": verdict in VERDICTS[:2], "numbers": numbers, "reason": reason}


def _metric_value(metrics: Mapping[str, float], metric: str) -> float:
    if metric == "mse_position":
        return float(sum(metrics.get(f"mse_{s}", np.nan) for s in ("x", "y", "z")))
    return float(metrics.get(metric, np.nan))


def _run_name(r: Mapping[str, Any]) -> str:
    return f"{RUN_LABELS.get(r['controller'], r['controller'])} {CASE_LABELS[r['case']]}"


def commanded_beyond_bounds(metrics: Mapping[str, float]) -> str:
    """The commanded inputs beyond their bounds in one run (the saturation clipped them): ``0``, or per input so
    commanded its samples and the commanded value furthest out (``τ_l: 23 samples, to −4.28 N·m``); ``–``
    when the run has no such metric."""
    if "commanded_violation_count" not in metrics:
        return "–"
    if not metrics["commanded_violation_count"]:
        return "0"
    parts = []
    for u in INPUT_NAMES:
        n = int(metrics.get(f"commanded_violation_count_{u}", 0))
        if n:
            value = f"{metrics[f'commanded_extreme_{u}']:.3g}".replace("-", "−")
            parts.append(f"{SYMBOL[u]}: {n} sample{'s' if n > 1 else ''}, to {value} {TV_UNITS[u]}")
    return "; ".join(parts)


# ----------------------------------------------------------------------------- what the claims are judged on
@dataclasses.dataclass(frozen=True)
class Evidence:
    """What the claims are judged on, gathered from the protocol's results."""

    #: (controller, case) → result.
    by: Mapping[tuple[str, str], Mapping[str, Any]]
    #: The runs of :data:`RUNS` whose nominal case completed, and their metrics.
    nominal: Mapping[str, Mapping[str, float]]
    #: The LQR baselines among them, the one the claims are decided against first.
    baselines: tuple[str, ...]
    #: diagnostic label → metrics, for the diagnostic runs that completed.
    diagnostics: Mapping[str, Mapping[str, float]]
    #: The static MSE floor (:func:`~.floor.static_mse_floor`), or None / empty for none.
    floor: Mapping[str, float] | None
    #: The results of the protocol's cases (:data:`CASES`), without the diagnostics.
    protocol: tuple[Mapping[str, Any], ...]

    @classmethod
    def of(cls, results: Sequence[Mapping[str, Any]], floor: Mapping[str, float] | None) -> Evidence:
        by = {(r["controller"], r["case"]): r for r in results}
        done = [c for c in RUNS if (c, "nominal") in by and by[(c, "nominal")]["status"] == "ok"]
        return cls(by=by, nominal={c: by[(c, "nominal")]["metrics"] for c in done},
                   baselines=tuple(b for b in BASELINES if b in done),
                   diagnostics={r["case"]: r["metrics"] for r in results if r["case"] not in CASES and r["status"] == "ok"},
                   floor=floor, protocol=tuple(r for r in results if r["case"] in CASES))

    @property
    def complete(self) -> bool:
        """Both MPCs and at least one LQR completed their nominal runs: the nominal claims can be judged."""
        return all(c in self.nominal for c in ("i_ssmpc", "ni_ssmpc")) and bool(self.baselines)

    @property
    def present(self) -> list[str]:
        return list(self.nominal)

    def value(self, run: str, metric: str) -> float:
        """``metric`` of ``run``'s nominal case (NaN where it did not complete)."""
        return _metric_value(self.nominal[run], metric) if run in self.nominal else float("nan")


class Claim(Protocol):
    """A claim: its id, its words, and its verdict on the evidence (None where it does not apply)."""

    id: str
    text: str

    def judge(self, evidence: Evidence) -> dict[str, Any] | None: ...


# ----------------------------------------------------------------------------- rankings of the nominal runs
@dataclasses.dataclass(frozen=True)
class Ranking:
    """A claim that one metric of the nominal runs is ordered: ``smaller < larger`` for every pair, beyond a tie.

    ``"lqr"`` in ``pairs`` stands for the LQR baseline: the claim is decided against the dissertation's LQR
    (Appendix A.2) when it ran, with the Riccati LQR beside it. ``metric``: a key of the runs' metrics, or
    ``"mse_position"`` (x + y + z). ``table``: the dissertation's table that holds the metric. ``tie``: the
    relative difference under which two values are a tie.
    """

    id: str
    text: str
    metric: str
    pairs: tuple[tuple[str, str], ...]
    table: Mapping[str, Mapping[str, float]]
    unit: str
    tie: float = TIE

    def runs(self) -> list[str]:
        """The dissertation's controllers the claim compares, in the tables' order."""
        return sorted({r for p in self.pairs for r in p}, key=CONTROLLERS.index)

    def with_baseline(self, baseline: str) -> list[tuple[str, str]]:
        return [tuple(baseline if r == "lqr" else r for r in p) for p in self.pairs]

    def table_value(self, controller: str) -> float:
        """The dissertation's value of the metric for one of its :data:`CONTROLLERS`."""
        if self.metric == "mse_position":
            return float(sum(self.table[s][controller] for s in ("x", "y", "z")))
        return float(self.table[self.metric.split("_", 1)[1]][controller])

    def judge(self, evidence: Evidence) -> dict[str, Any] | None:
        return judge_ranking(self, evidence) if evidence.complete else None


def _ranking_numbers(claim: Ranking, ev: Evidence) -> str:
    return (", ".join(f"{RUN_LABELS[r]} {_fmt(ev.value(r, claim.metric))}" for r in ev.present) + f" [{claim.unit}]"
            + "; dissertation: " + ", ".join(f"{LABELS[c]} {_fmt(claim.table_value(c))}" for c in CONTROLLERS))


def judge_ranking(claim: Ranking, ev: Evidence) -> dict[str, Any]:
    """The verdict of a :class:`Ranking` claim, with its numbers and reason (``ev`` must be complete)."""
    def value(r: str) -> float:
        return ev.value(r, claim.metric)

    held = {b: _compare(claim.with_baseline(b), value, claim.tie) for b in ev.baselines}
    numbers = _ranking_numbers(claim, ev)
    decide = ev.baselines[0]  # the dissertation's LQR when it ran
    if all(ok for ok, _ in held.values()):
        return _claim(claim.text, VERDICTS[0], numbers)
    if decide == "lqr_a2" and held["lqr_a2"][0]:
        return _claim(claim.text, VERDICTS[1], numbers, "with the Riccati LQR: " + "; ".join(held["lqr"][1]))
    physical = _floor_reason(claim, ev)
    if physical:
        return _claim(claim.text, VERDICTS[2], numbers, physical)
    holds_riccati = decide != "lqr" and "lqr" in held and held["lqr"][0]
    return _claim(claim.text, VERDICTS[3], numbers, _measured_cause(claim, ev, held[decide][1], decide, holds_riccati))


def _floor_reason(claim: Ranking, ev: Evidence) -> str:
    """The γ static floor explains the claim if the dissertation's LQR is below it and all our runs are on or above it."""
    name = claim.metric.removeprefix("mse_")
    floor = ev.floor
    if floor is None or name not in floor or not name.startswith("gamma") or floor[name] <= 0:
        return ""
    f = floor[name]
    under = f * (1 - claim.tie)
    diss = {c: TABLE_6[name][c] for c in CONTROLLERS}
    ours = {r: ev.value(r, claim.metric) for r in ev.present}
    if not (diss["lqr"] < under and all(math.isfinite(v) and v >= under for v in ours.values())):
        return ""
    return (f"the static floor of the {SYMBOL[name]} MSE over the Table 4 steps is {f:.4f} rad² and Table 6's LQR "
            f"({diss['lqr']:.4f}, {diss['lqr'] / f:.2f}× the floor) is below it, where no controller that settles on "
            f"this model can go. Once x, y, z, ψ are held the settled load angles solve B(q)u + F_ext = G(q) "
            f"(10 equations, 10 unknowns), so the controller cannot change them. Table 6's MPCs sit on the floor "
            f"({diss['i_ssmpc']:.4f} / {diss['ni_ssmpc']:.4f}, {diss['i_ssmpc'] / f:.2f}× / {diss['ni_ssmpc'] / f:.2f}×); "
            "ours: " + ", ".join(f"{RUN_LABELS[r]} {v:.4f} ({v / f:.2f}×)" for r, v in ours.items()))


def _diagnostic_causes(labels: Sequence[str]) -> dict[str, tuple[str, dict[str, str]]]:
    """Cause → (words, {controller: diagnostic label}) among the diagnostic runs present."""
    causes: dict[str, tuple[str, dict[str, str]]] = {}
    for suffix, words in (("no_integral_bound", "the integral-bound reading (without the ±0.5 bound)"),
                          ("integral_clamp", "the integral-bound reading (with the ±0.5 anti-windup clamp)")):
        runs = {c: f"{c}_{suffix}" for c in ("i_ssmpc", "ni_ssmpc") if f"{c}_{suffix}" in labels}
        if runs:
            causes["integral_bound"] = (words, runs)
    if "ni_ssmpc_riccati_M5" in labels:
        causes["move_blocking"] = ("move blocking with the LMI terminal weight (NI-SSMPC with the LQR "
                                   "cost-to-go and M = N)", {"ni_ssmpc": "ni_ssmpc_riccati_M5"})
    return causes


def _with_diagnostic(claim: Ranking, ev: Evidence, baseline: str, words: str,
                     runs: Mapping[str, str]) -> tuple[str, bool]:
    """The claim with the diagnostic runs ``runs`` (controller → label) in place of the protocol's: in words, and
    whether it then holds."""
    subst = {c: ev.diagnostics[label] for c, label in runs.items()}

    def value(r: str) -> float:
        return _metric_value(subst[r], claim.metric) if r in subst else ev.value(r, claim.metric)

    ok, _ = _compare(claim.with_baseline(baseline), value, claim.tie)
    changed = ", ".join(f"{RUN_LABELS[c]} {_fmt(ev.value(c, claim.metric))} → {_fmt(value(c))}"
                        for c in runs if c in claim.runs())
    return f"{words}: {changed} ({'the claim then holds' if ok else 'still does not hold'})", ok


def _table_departure(claim: Ranking, ev: Evidence, baseline: str) -> str:
    """The run furthest from the dissertation's table (by the ratio ours / dissertation's), and every ratio."""
    ratios = {r: ev.value(r, claim.metric) / claim.table_value("lqr" if r == "lqr_a2" else r)
              for r in ([baseline] + [c for c in claim.runs() if c != "lqr"])}
    worst = max(ratios, key=lambda r: abs(math.log(ratios[r])) if ratios[r] > 0 and math.isfinite(ratios[r]) else 0)
    return ("no diagnostic run flips it; the largest departure from the dissertation's table is "
            f"{RUN_LABELS[worst]} at {ratios[worst]:.2f}× its value (ours / dissertation's: "
            + ", ".join(f"{RUN_LABELS[r]} {q:.2f}×" for r, q in ratios.items()) + ")")


def _measured_cause(claim: Ranking, ev: Evidence, broken: list[str], baseline: str, holds_riccati: bool) -> str:
    """Why a claim fails against ``baseline``: ties, diagnostic runs that flip it, ratios to the tables."""
    parts = [f"with {'the dissertation’s' if baseline == 'lqr_a2' else 'the Riccati'} LQR: " + "; ".join(broken)]
    if holds_riccati:
        parts.append("it holds with the Riccati LQR")
    flips = []
    for words, runs in _diagnostic_causes(list(ev.diagnostics)).values():
        if any(c in runs for c in claim.runs()):
            part, ok = _with_diagnostic(claim, ev, baseline, words, runs)
            parts.append(part)
            flips += [words] if ok else []
    cause = f"measured cause: {' and '.join(flips)}" if flips else _table_departure(claim, ev, baseline)
    if any("ties" in b for b in broken) and not flips:
        cause = f"a tie within {_percent(claim.tie)}; " + cause
    return cause + ". " + "; ".join(parts)


# ----------------------------------------------------------------------------- the other claims
@dataclasses.dataclass(frozen=True)
class Below:
    """A claim that one metric of one run's nominal case is below ``limit`` (``unit``)."""

    id: str
    text: str
    run: str
    metric: str
    limit: float
    unit: str
    #: The metric's short name in the numbers, and its name in the reason.
    short: str
    quantity: str

    def judge(self, evidence: Evidence) -> dict[str, Any] | None:
        if not evidence.complete:
            return None
        v = evidence.nominal[self.run].get(self.metric, np.nan)
        ok = v < self.limit
        return _claim(self.text, VERDICTS[0] if ok else VERDICTS[3], f"{self.short} {v:.3g} {self.unit}",
                      "" if ok else f"measured cause: {self.quantity} is above {self.limit:g} {self.unit}")


@dataclasses.dataclass(frozen=True)
class NominalRunsComplete:
    """Stands in for the nominal claims when the runs they need did not all complete."""

    id: str
    text: str

    def judge(self, evidence: Evidence) -> dict[str, Any] | None:
        if evidence.complete:
            return None
        status = "; ".join(f"{RUN_LABELS[c]}: {evidence.by.get((c, 'nominal'), {}).get('status', 'missing')} "
                           f"{evidence.by.get((c, 'nominal'), {}).get('reason', '')}" for c in RUNS)
        return _claim(self.text, VERDICTS[3], status, "the protocol's nominal runs did not all complete")


@dataclasses.dataclass(frozen=True)
class InputsWithinBounds:
    """A claim that no applied input leaves its bounds in any run of the protocol's cases (a run without
    metrics, e.g. one that failed, is not evidence that it did not; its numbers give the largest excursion of the
    runs that have one)."""

    id: str
    text: str

    def judge(self, evidence: Evidence) -> dict[str, Any] | None:
        viol = {_run_name(r): r["metrics"].get("input_violation_max", np.nan) for r in evidence.protocol}
        bad = [k for k, v in viol.items() if not v == 0]
        largest = max((v for v in viol.values() if not math.isnan(v)), default=0.0)
        return _claim(self.text, VERDICTS[0] if not bad else VERDICTS[3],
                      f"largest excursion {largest:.3g} N or N·m over {len(viol)} runs"
                      + _clipped(evidence.protocol),
                      "" if not bad else "measured cause: inputs outside their bounds in " + ", ".join(bad))


def _clipped(runs: Sequence[Mapping[str, Any]]) -> str:
    """What the saturation clipped: the runs whose commanded inputs went beyond the bounds (the applied ones
    stay within them because of it), or nothing when no run has the commanded metrics."""
    counted = [r for r in runs if "commanded_violation_count" in r["metrics"]]
    if not counted:
        return ""
    beyond = [r for r in counted if r["metrics"]["commanded_violation_count"]]
    if not beyond:
        return "; no commanded input beyond its bounds either"
    return ("; held by the saturation: commanded beyond bounds in " + str(len(beyond)) + " of "
            + str(len(counted)) + " runs (" + "; ".join(f"{_run_name(r)}, {commanded_beyond_bounds(r['metrics'])}"
                                                        for r in beyond) + ")")


@dataclasses.dataclass(frozen=True)
class UncertainRunsBounded:
    """A claim that every ±30 % run completes (stays bounded); does not apply without such runs."""

    id: str
    text: str

    def judge(self, evidence: Evidence) -> dict[str, Any] | None:
        unc = [r for r in evidence.protocol if r["case"] != "nominal"]
        if not unc:
            return None
        unbounded = [f"{_run_name(r)}: {r['status']} {r.get('reason', '')}" for r in unc if r["status"] != "ok"]
        return _claim(self.text, VERDICTS[0] if not unbounded else VERDICTS[3],
                      f"{len(unc) - len(unbounded)} of {len(unc)} runs ok",
                      "" if not unbounded else "measured cause: " + "; ".join(unbounded))


# ----------------------------------------------------------------------------- the claims
_MPCS_BELOW_LQR = (("i_ssmpc", "lqr"), ("ni_ssmpc", "lqr"))

#: The claims on the ranking of the nominal runs (Tables 5 and 6).
RANKINGS: tuple[Ranking, ...] = (
    *(Ranking(f"tv_mpcs_below_lqr_{u}", f"both MPCs have lower TV than LQR on {u}", f"tv_{u}", _MPCS_BELOW_LQR,
              TABLE_5, TV_UNITS[u]) for u in ("f_r", "f_l")),
    *(Ranking(f"tv_i_ssmpc_lowest_{u}", f"I-SSMPC has the lowest TV on {u}", f"tv_{u}",
              (("i_ssmpc", "lqr"), ("i_ssmpc", "ni_ssmpc")), TABLE_5, TV_UNITS[u]) for u in INPUT_NAMES),
    *(Ranking(f"mse_mpcs_below_lqr_{s}", f"both MPCs have lower MSE than LQR on {s}", f"mse_{s}", _MPCS_BELOW_LQR,
              TABLE_6, "m²") for s in ("x", "y", "z")),
    Ranking("mse_position_ni_ssmpc_lowest", "NI-SSMPC has the lowest position MSE (x + y + z)", "mse_position",
            (("ni_ssmpc", "lqr"), ("ni_ssmpc", "i_ssmpc")), TABLE_6, "m²"),
    *(Ranking(f"mse_lqr_below_mpcs_{s}", f"LQR has lower MSE than both MPCs on {s}", f"mse_{s}",
              (("lqr", "i_ssmpc"), ("lqr", "ni_ssmpc")), TABLE_6, "rad²") for s in ("gamma_1", "gamma_2")),
)

#: Every claim, in the order of the report: :func:`check_claims` judges each on the protocol's results.
CLAIMS: tuple[Claim, ...] = (
    *RANKINGS,
    *(Below(f"{k}_tracks_circle", f"{RUN_LABELS[k]} tracks the circle (position RMSE below 0.1 m)", k,
            "position_rmse_m", 0.1, "m", "RMSE", "the position RMSE") for k in ("i_ssmpc", "ni_ssmpc")),
    NominalRunsComplete("nominal_runs_complete", "nominal runs completed"),
    InputsWithinBounds("inputs_within_bounds", "no applied input leaves its bounds (all runs)"),
    UncertainRunsBounded("uncertain_runs_bounded", "all ±30 % runs stay bounded"),
)


def check_claims(results: list[dict[str, Any]], mse: pd.DataFrame, tv: pd.DataFrame,
                 floor: Mapping[str, float] | None = None) -> list[dict[str, Any]]:
    """The qualitative claims of Sections 5.5 and 7 (:data:`CLAIMS`), each with its verdict, numbers and reason.

    ``floor``: the static MSE floor of :func:`~.floor.static_mse_floor` that the "not
    reproducible on this model" verdict of the load-angle claims rests on (default: computed
    for the Table 4 steps over the runs' duration; ``{}``: none). ``mse``, ``tv``: the tables of
    :func:`~.runs.tables` (the verdicts are computed from the results' metrics).
    """
    if floor is None and results:
        floor = protocol_floor(float(results[0].get("duration", 100.0)))
    evidence = Evidence.of(results, floor)
    return [verdict for claim in CLAIMS if (verdict := claim.judge(evidence)) is not None]


def summary_line(claims: Sequence[Mapping[str, Any]]) -> str:
    """One line: how many claims ended in each of the four verdicts."""
    n = {v: sum(c["verdict"] == v for c in claims) for v in VERDICTS}
    return (f"Summary of {len(claims)} claims: {n[VERDICTS[0]]} reproduced, {n[VERDICTS[1]]} reproduced with the "
            f"dissertation's LQR, {n[VERDICTS[2]]} not reproducible on this model, {n[VERDICTS[3]]} differ.")
