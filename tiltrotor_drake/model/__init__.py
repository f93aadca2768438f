"""The vehicle model: parameters (Table 1), the Euler–Lagrange dynamics and their generated
kernels, the hover equilibrium (Table 2) and reference input, trajectories, and the vehicle
description that generates the SDF. Plain math: no Drake systems."""
