"""Matplotlib figures in the style of the dissertation's Figures 9–20."""

from __future__ import annotations

import pathlib
from collections.abc import Mapping

import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from tiltrotor_drake.model.params import INPUT_NAMES  # noqa: E402

_LABELS = {
    "x": "x [m]", "y": "y [m]", "z": "z [m]", "phi": "φ [rad]", "theta": "θ [rad]", "psi": "ψ [rad]",
    "alpha_r": "α_r [rad]", "alpha_l": "α_l [rad]", "gamma_1": "γ₁ [rad]", "gamma_2": "γ₂ [rad]",
    "f_r": "f_r [N]", "f_l": "f_l [N]", "tau_r": "τ_r [N·m]", "tau_l": "τ_l [N·m]",
}

#: Figure name → the signals it shows (positions, attitude, rotors and load, inputs).
FIGURES: dict[str, tuple[str, ...]] = {
    "positions": ("x", "y", "z"),
    "attitude": ("phi", "theta", "psi"),
    "rotors_load": ("alpha_r", "alpha_l", "gamma_1", "gamma_2"),
    "inputs": INPUT_NAMES,
}


def plot_signals(runs: Mapping[str, pd.DataFrame], signals: tuple[str, ...], title: str = "", reference: bool = True):
    """One subplot per signal, one line per run, the reference dashed (from the first run)."""
    fig, axes = plt.subplots(len(signals), 1, figsize=(8, 1.9 * len(signals) + 0.6), sharex=True)
    axes = list(axes) if len(signals) > 1 else [axes]
    for ax, name in zip(axes, signals):
        for label, frame in runs.items():
            ax.plot(frame["time"], frame[name], lw=1.0, label=label)
        first = next(iter(runs.values()))
        if reference and f"{name}_ref" in first:
            ax.plot(first["time"], first[f"{name}_ref"], "k--", lw=0.9, label="reference")
        ax.set_ylabel(_LABELS.get(name, name))
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, ncol=min(4, len(runs) + 1))
    axes[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_path_3d(runs: Mapping[str, pd.DataFrame], title: str = ""):
    """The flown paths and the reference in 3-D (Figure 8 style)."""
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    first = next(iter(runs.values()))
    ax.plot(first["x_ref"], first["y_ref"], first["z_ref"], "k--", lw=0.9, label="reference")
    for label, frame in runs.items():
        ax.plot(frame["x"], frame["y"], frame["z"], lw=1.0, label=label)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig


def save_run_figures(runs: Mapping[str, pd.DataFrame], out_dir: str | pathlib.Path, prefix: str = "") -> list[pathlib.Path]:
    """Write the four time-series figures and the 3-D path as PNG files; return their paths."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, signals in FIGURES.items():
        fig = plot_signals(runs, signals, reference=name != "inputs", title=f"{prefix} {name}".strip())
        path = out_dir / f"{prefix + '_' if prefix else ''}{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    fig = plot_path_3d(runs, title=prefix)
    path = out_dir / f"{prefix + '_' if prefix else ''}path3d.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    paths.append(path)
    return paths
