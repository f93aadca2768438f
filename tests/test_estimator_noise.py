"""The estimator's process noise (Van Loan) against the closed form of integrator chains."""

import numpy as np

from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.sensing.estimation import LinearVehicleModel


def test_process_noise_of_decoupled_integrator_chains():
    """With A = [[0, I], [0, 0]], B = 0, M⁻¹ = I each coordinate j is the chain d → q̈ → q̇ → q with white
    acceleration of PSD q_j and a random-walk disturbance of intensity w_j²; Q of (q, q̇, d) over dt is
    q_j·[[dt³/3, dt²/2, 0], [dt²/2, dt, 0], [0, 0, 0]] + w_j²·[[dt⁵/20, dt⁴/8, dt³/6], [dt⁴/8, dt³/3, dt²/2], [dt³/6, dt²/2, dt]]."""
    A = np.zeros((20, 20))
    A[:10, 10:] = np.eye(10)
    dt = 0.02
    psd = np.linspace(0.1, 1.0, 10)
    walk = np.linspace(0.5, 2.0, 10)
    model = LinearVehicleModel.build(A, np.zeros((20, 4)), np.eye(10), hover_equilibrium(), dt, psd, walk)
    white = np.array([[dt**3 / 3, dt**2 / 2, 0], [dt**2 / 2, dt, 0], [0, 0, 0]])
    chain = np.array([[dt**5 / 20, dt**4 / 8, dt**3 / 6], [dt**4 / 8, dt**3 / 3, dt**2 / 2], [dt**3 / 6, dt**2 / 2, dt]])
    expected = np.zeros((30, 30))
    for j in range(10):
        idx = np.array([j, 10 + j, 20 + j])
        expected[np.ix_(idx, idx)] = psd[j] * white + walk[j] ** 2 * chain
    # expm of the Van Loan matrix is accurate to a few ulps of its largest entry (dt = 0.02, Q ≤ 0.08)
    np.testing.assert_allclose(model.Q, expected, rtol=1e-12, atol=1e-16)
    # and Φ is the integrator chain: q⁺ = q + dt·q̇ + dt²/2·d, q̇⁺ = q̇ + dt·d
    np.testing.assert_allclose(model.Phi[0, [0, 10, 20]], [1.0, dt, dt**2 / 2], rtol=1e-14)
