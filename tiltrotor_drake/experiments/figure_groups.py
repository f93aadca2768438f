"""The figures' groups of signals, without matplotlib: what each figure of :mod:`.plotting` shows and reads.

The protocol's main process plans its figures from these (:func:`~tiltrotor_drake.experiments.reproduce.figure_tasks`)
and only its workers, which draw them, import matplotlib.
"""

from __future__ import annotations

from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES

#: Figure name → (title in words, the signals it shows, what is drawn: values, values with a zoom inset where
#: the runs depart most from their reference (``tracked``: centimetres on metres), errors or inputs).
GROUPS: dict[str, tuple[str, tuple[str, ...], str]] = {
    "positions": ("position and its reference (inset: where the runs depart most from it)", ("x", "y", "z"),
                  "tracked"),
    "tracking_errors": ("tracking errors (run minus reference)", ("x", "y", "z", "psi"), "error"),
    "attitude": ("attitude (the reference is the hover equilibrium; ψ is tracked)", ("phi", "theta", "psi"), "value"),
    "rotors_load": ("rotor tilts and load angles", ("alpha_r", "alpha_l", "gamma_1", "gamma_2"), "value"),
    "inputs": ("thrusts and servo torques, with the actuator bounds", INPUT_NAMES, "input"),
    "inputs_detail": ("thrusts and servo torques from 34 s to 42 s (the Table 4 θ and ψ steps), where the "
                      "total variation shows", INPUT_NAMES, "value"),
}
#: Time windows [s] of the groups that zoom in (the others show the whole run).
WINDOWS: dict[str, tuple[float, float]] = {"inputs_detail": (34.0, 42.0)}
#: The groups :func:`~tiltrotor_drake.experiments.plotting.save_run_figures` draws by default (the zoomed ones are for the Chapter 5 protocol).
DEFAULT_GROUPS: tuple[str, ...] = tuple(name for name in GROUPS if name not in WINDOWS)
#: Backwards-compatible view: figure name → signals.
FIGURES: dict[str, tuple[str, ...]] = {name: signals for name, (_, signals, _) in GROUPS.items()}


def figure_columns(group: str) -> set[str]:
    """The logged columns a figure of ``group`` (a name of :data:`GROUPS`, or ``path3d``) reads: its signals and
    their references, time, the disturbance (``F_*``, the step times and the settled curve) and ψ_ref."""
    signals = ("x", "y", "z") if group == "path3d" else GROUPS[group][1]
    return ({"time", "psi_ref"} | {f"F_{c}" for c in COORDINATE_NAMES} | set(signals)
            | {f"{s}_ref" for s in signals})
