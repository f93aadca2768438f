"""What the protocol compares against: the dissertation's controllers and its Tables 5 and 6, with units
and symbols for the tables of the report."""

from __future__ import annotations

from tiltrotor_drake.model.params import COORDINATE_NAMES

#: The dissertation's three controllers (the columns of Tables 5 and 6).
CONTROLLERS: tuple[str, ...] = ("lqr", "i_ssmpc", "ni_ssmpc")
#: The dissertation's names of its three controllers (as in Tables 5 and 6).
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
#: Units of the rows of mse.csv and tv.csv.
MSE_UNITS = {c: ("m²" if c in ("x", "y", "z") else "rad²") for c in COORDINATE_NAMES}
TV_UNITS = {"f_r": "N", "f_l": "N", "tau_r": "N·m", "tau_l": "N·m"}
#: The printed symbol of each coordinate and input.
SYMBOL = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ", "alpha_r": "α_r", "alpha_l": "α_l",
          "gamma_1": "γ₁", "gamma_2": "γ₂", "f_r": "f_r", "f_l": "f_l", "tau_r": "τ_r", "tau_l": "τ_l"}
