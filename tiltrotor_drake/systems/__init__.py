"""Drake systems of tiltrotor_drake (the wiring; the math lives in the parent package)."""
