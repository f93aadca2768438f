"""Why the I-SSMPC's position RMSE is above the LQR's on 10 of the 21 envelope cases (docs/envelope_gap/README.md).

Three parts, every number computed here:

1. design: the envelope's LQR gain against the MPC designs' fallback gain, the LMI's terminal weight L
   against the Riccati solution of the same weights, the unconstrained MPC gains against the LQR gains
   (24-state K of Σ_ρ, Σ_λ on ũ; 28-state K̄ of Σ_ρ, Σ_λ on Δũ, the I-SSMPC's own infinite-horizon problem);
2. linear: the 1 N x step flown on the linear hover model (forward Euler, t_s) by the linear laws —
   no constraint, no nonlinearity, no governor — position RMSE and the two costs;
3. flown: the envelope cases on the nonlinear plant for the three controllers and variants that remove
   one difference at a time; from the logs: position RMSE, J_u = Σ x̃ᵀΣ_ρx̃ + ũᵀΣ_λũ (the LQR's and
   NI-SSMPC's objective), J_Δ = Σ x̃ᵀΣ_ρx̃ + Δũᵀ Σ_λ Δũ (the I-SSMPC's), input total variation,
   samples with an active QP constraint / a fallback level > 0 / a saturated input.

x̃ is the error to the true reference (not the governed one) in the reference's heading frame, with
ξ = Σ t_s·(p − p_r, ψ − ψ_r) in the world frame rotated into it; ũ = u (applied, after the saturation)
− u_r; Δũ(k) = ũ(k) − ũ(k−1), ũ(−1) = 0. Same definition for every controller.

Usage: python docs/envelope_gap/envgap.py [--cases 0,3,...] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

import numpy as np
import pandas as pd

from tiltrotor_drake.control.design import NominalDesign
from tiltrotor_drake.control.heading import integral_to_heading, state_error
from tiltrotor_drake.control.linearization import ModelKind
from tiltrotor_drake.control.lqr import LqrController, discrete_lqr
from tiltrotor_drake.control.mpc import ControllerKind as CK
from tiltrotor_drake.control.mpc import IncrementalMpcSettings, NonIncrementalMpcSettings, make_mpc
from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.params import TiltrotorParams

TS = 0.012

#: Variants flown on the nonlinear plant: label → controller dict (merged into the envelope case's).
VARIANTS: dict[str, dict] = {
    "LQR": {"kind": "lqr"},
    "I": {"kind": "i_ssmpc"},
    "NI": {"kind": "ni_ssmpc"},
    # I-SSMPC without the state box (no box, no BoxRelaxation): what the constraints cost.
    "I nobox": {"kind": "i_ssmpc", "state_constraints": False},
    # I-SSMPC, Riccati terminal weight of its own 28-state model, M = N = 5, no box: the Δũ-weighted LQR K̄
    # exactly while no input bound binds (its infinite-horizon problem).
    "I ric M5 nobox": {"kind": "i_ssmpc", "terminal_cost": "riccati", "control_horizon": 5, "state_constraints": False},
    # One factor at a time on the I-SSMPC (state box kept): M = N = 5 with the LMI's L; the Riccati L with M = 1.
    "I M5": {"kind": "i_ssmpc", "control_horizon": 5},
    "I ric": {"kind": "i_ssmpc", "terminal_cost": "riccati"},
    # NI-SSMPC likewise: must be the LQR itself (checks the MPC wrapper: heading frame, integral, memory).
    "NI ric M5 nobox": {"kind": "ni_ssmpc", "terminal_cost": "riccati", "control_horizon": 5, "state_constraints": False},
}


# ----------------------------------------------------------------------------- 1. design numbers
def design_numbers() -> dict:
    d = NominalDesign.cached(TiltrotorParams())
    inc, non = d.mpc_design(CK.I_SSMPC), d.mpc_design(CK.NI_SSMPC)
    lqr = LqrController(d.params, d.weights, model=d.error_model)
    A24, B24 = d.error_model.model(np.zeros(3), ModelKind.NONINCREMENTAL)
    A28, B28 = d.error_model.model(np.zeros(3), ModelKind.INCREMENTAL)
    R = d.weights.input_weight()
    K24, S24 = discrete_lqr(A24, B24, d.weights.state_weight(), R)
    K28, S28 = discrete_lqr(A28, B28, d.weights.state_weight(ModelKind.INCREMENTAL), R)
    out = {
        "max|K_envelope_LQR - K_fallback(I)|": float(np.abs(lqr.K_hover - inc.lqr_gain).max()),
        "max|K_envelope_LQR - K_fallback(NI)|": float(np.abs(lqr.K_hover - non.lqr_gain).max()),
        "max|K_fallback|": float(np.abs(inc.lqr_gain).max()),
    }
    for name, L, S in (("NI", non.terminal_weight, S24), ("I", inc.terminal_weight, S28)):
        ev = np.linalg.eigvals(np.linalg.solve(S, L)).real
        out[f"{name}: ||L_LMI - P_DARE||_F/||P_DARE||_F"] = float(np.linalg.norm(L - S) / np.linalg.norm(S))
        out[f"{name}: eig(P_DARE^-1 L_LMI) min..max"] = [float(ev.min()), float(ev.max())]
    # The terminal weight's certificate over the acceleration box (3.45): max eig of
    # (A_i + B K_t)ᵀ L (A_i + B K_t) − L + Q + K_tᵀ R K_t over the 8 vertices (≤ 0: a decrease at every vertex).
    from tiltrotor_drake.control.linearization import box_vertices

    Q28 = d.weights.state_weight(ModelKind.INCREMENTAL)
    for name, L, Kt in (("LMI L", inc.terminal_weight, inc.terminal_gain), ("DARE P", S28, -K28)):
        worst = -np.inf
        for a in box_vertices():
            A, B = d.error_model.model(a, ModelKind.INCREMENTAL)
            Acl = A + B @ Kt
            worst = max(worst, float(np.linalg.eigvalsh(Acl.T @ L @ Acl - L + Q28 + Kt.T @ R @ Kt).max()))
        out[f"I: {name}, max eig of the decrease condition over the 8 vertices"] = worst
    gains = {}
    for label, design, cls, m, terminal in (
        ("NI (LMI, N5 M2)", non, NonIncrementalMpcSettings, 2, None),
        ("NI (DARE, N5 M2)", non, NonIncrementalMpcSettings, 2, S24),
        ("NI (DARE, N5 M5)", non, NonIncrementalMpcSettings, 5, S24),
        ("I (LMI, N5 M1)", inc, IncrementalMpcSettings, 1, None),
        ("I (DARE, N5 M1)", inc, IncrementalMpcSettings, 1, S28),
        ("I (DARE, N5 M5)", inc, IncrementalMpcSettings, 5, S28),
        ("I (LMI, N5 M5)", inc, IncrementalMpcSettings, 5, None),
    ):
        des = design if terminal is None else design.replace(terminal_weight=terminal)
        mpc = make_mpc(des, cls(control_horizon=m, backend="daqp", state_constraints=False, input_constraints=False))
        Ku = mpc.unconstrained_gain()
        ref = -K24 if design is non else -K28
        A, B = (A24, B24) if design is non else (A28, B28)
        rho = float(np.max(np.abs(np.linalg.eigvals(A + B @ Ku))))
        gains[label] = {"gain": Ku, "rel_diff_to_own_LQR": float(np.linalg.norm(Ku - ref) / np.linalg.norm(ref)),
                        "spectral_radius": rho}
    gains["LQR K (24)"] = {"gain": -K24, "rel_diff_to_own_LQR": 0.0,
                           "spectral_radius": float(np.max(np.abs(np.linalg.eigvals(A24 - B24 @ K24))))}
    gains["dU-LQR Kbar (28)"] = {"gain": -K28, "rel_diff_to_own_LQR": 0.0,
                                 "spectral_radius": float(np.max(np.abs(np.linalg.eigvals(A28 - B28 @ K28))))}
    return {"design": d, "numbers": out, "gains": gains, "A24": A24, "B24": B24, "K24": K24, "S24": S24,
            "K28": K28, "S28": S28}


# ----------------------------------------------------------------------------- 2. linear step
def linear_step(info: dict, duration: float = 10.0, t_step: float = 1.0, force: float = 1.0) -> pd.DataFrame:
    """1 N on x from t_step on the linear 24-state hover model, every law of ``info['gains']``."""
    d = info["design"]
    A, B = info["A24"], info["B24"]
    q = d.equilibrium.q((0.0, 0.0, 1.5))
    e = np.zeros(24)
    e[10:20] = TS * np.linalg.solve(dynamics.mass_matrix(q, d.params), np.eye(10)[0]) * force  # forward Euler
    Q, R = d.weights.state_weight(), d.weights.input_weight()
    n = int(round(duration / TS))
    rows = []
    for label, g in info["gains"].items():
        K = g["gain"]
        x, u = np.zeros(24), np.zeros(4)
        pos2, Jx, Ju, Jd, tv = 0.0, 0.0, 0.0, 0.0, np.zeros(4)
        for k in range(n):
            if K.shape[1] == 24:
                u_new = K @ x
            else:
                u_new = u + K @ np.concatenate([x, u])
            du = u_new - u
            Jx += x @ Q @ x
            Ju += u_new @ R @ u_new
            Jd += du @ R @ du
            tv += np.abs(du)
            u = u_new
            pos2 += float(x[:3] @ x[:3])
            x = A @ x + B @ u + (e if k * TS >= t_step else 0.0)
        rows.append({"law": label, "position_rmse_m": math.sqrt(pos2 / n), "J_x": Jx, "J_u (x+u)": Jx + Ju,
                     "J_du (x+du)": Jx + Jd, "TV_f [N]": tv[0] + tv[1], "TV_tau [Nm]": tv[2] + tv[3],
                     "rel_diff_to_own_LQR": g["rel_diff_to_own_LQR"], "spectral_radius": g["spectral_radius"]})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- 3. flown
def costs_from_frame(frame: pd.DataFrame, info: dict) -> dict:
    """Position RMSE, J_x, J_u, J_Δ, TV, constrained-sample counts of one logged run."""
    d = info["design"]
    Q, R = d.weights.state_weight(), d.weights.input_weight()
    names = ["x", "y", "z", "phi", "theta", "psi", "alpha_r", "alpha_l", "gamma_1", "gamma_2"]
    names += [f"{c}_dot" for c in names]
    X = frame[names].to_numpy()
    Xr = frame[[f"{c}_ref" for c in names]].to_numpy()
    U = frame[["f_r", "f_l", "tau_r", "tau_l"]].to_numpy()
    Ur = frame[["f_r_ref", "f_l_ref", "tau_r_ref", "tau_l_ref"]].to_numpy()
    Uc = frame[["f_r_cmd", "f_l_cmd", "tau_r_cmd", "tau_l_cmd"]].to_numpy()
    xi = np.zeros(4)
    Jx = Ju = Jd = 0.0
    u_prev = np.zeros(4)
    pos2 = 0.0
    for k in range(len(frame)):
        e20 = state_error(X[k], Xr[k])
        psi_r = float(Xr[k, 5])
        xa = np.concatenate([e20, integral_to_heading(xi, psi_r)])
        ut = U[k] - Ur[k]
        du = ut - u_prev
        Jx += xa @ Q @ xa
        Ju += ut @ R @ ut
        Jd += du @ R @ du
        u_prev = ut
        w = X[k] - Xr[k]
        pos2 += float(w[:3] @ w[:3])
        xi = xi + TS * np.array([w[0], w[1], w[2], e20[5]])
    tv = np.abs(np.diff(U, axis=0)).sum(axis=0)
    out = {"position_rmse_m": math.sqrt(pos2 / len(frame)), "J_x": Jx, "J_u": Jx + Ju, "J_du": Jx + Jd,
           "TV_f": float(tv[0] + tv[1]), "TV_tau": float(tv[2] + tv[3]),
           "saturated_samples": int(np.any(np.abs(Uc - U) > 1e-9, axis=1).sum())}
    if "qp_active_constraints" in frame:
        out["active_qp_samples"] = int((frame["qp_active_constraints"].fillna(0) > 0).sum())
        out["fallback_samples"] = int((frame["fallback_level"].fillna(0) > 0).sum())
    else:
        out["active_qp_samples"] = out["fallback_samples"] = 0
    out["samples"] = len(frame)
    return out


def fly(case_ids: list[int], info: dict, variants: dict[str, dict] = VARIANTS) -> pd.DataFrame:
    from tiltrotor_drake.experiments.envelope import envelope_cases
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.experiments.simulate import run_scenario

    cases = envelope_cases()
    rows = []
    for i in case_ids:
        case = cases[i]
        for label, controller in variants.items():
            sc = dict(case["scenario"], name=f"envgap_{i:02d}", controller=dict(controller, qp_solver="daqp"))
            r = run_scenario(scenario_from_dict(sc))
            row = {"case_id": i, "case": case["name"], "variant": label, "status": r.status,
                   "envelope_rmse": r.metrics.get("position_rmse_m", math.nan)}
            row.update(costs_from_frame(r.frame, info))
            rows.append(row)
            print(f"{i:2d} {case['name'][:34]:34s} {label:16s} rmse {row['position_rmse_m']:.5f} "
                  f"J_u {row['J_u']:.4g} J_du {row['J_du']:.4g} act {row['active_qp_samples']} "
                  f"fb {row['fallback_samples']} sat {row['saturated_samples']}", file=sys.stderr, flush=True)
    return pd.DataFrame(rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--cases", default="all", help="comma-separated envelope case indices, 'all' or 'none'")
    p.add_argument("--variants", default="all", help="comma-separated variant labels, or 'all'")
    p.add_argument("--out", default="/tmp/envgap")
    args = p.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    info = design_numbers()
    print(json.dumps(info["numbers"], indent=1))
    lin = linear_step(info)
    pd.set_option("display.width", 250)
    pd.set_option("display.max_columns", 30)
    print(lin.round(6).to_string(index=False))
    lin.to_csv(out / "linear_step.csv", index=False)
    (out / "design.json").write_text(json.dumps(info["numbers"], indent=1))
    if args.cases == "none":
        return 0
    ids = list(range(21)) if args.cases == "all" else [int(c) for c in args.cases.split(",")]
    variants = VARIANTS if args.variants == "all" else {k: VARIANTS[k] for k in args.variants.split(",")}
    flown = fly(ids, info, variants)
    flown.to_csv(out / "flown.csv", index=False)
    print(flown.round(6).to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
