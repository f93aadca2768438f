"""Controller math: error-model LQR, prediction matrices, QP backends and the MPCs (no Drake systems)."""
