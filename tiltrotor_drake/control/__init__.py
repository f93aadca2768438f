"""Controller math, no Drake systems: the LTV error model and weights (:mod:`.linearization`),
the terminal-cost LMI (:mod:`.terminal_cost`), prediction matrices, QP backends, the MPCs,
the LQR and the per-scenario :class:`~tiltrotor_drake.control.design.NominalDesign`."""
