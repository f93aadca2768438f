"""``python -m tiltrotor_drake.model [path]``: rewrite the SDF of the default parameters."""

from tiltrotor_drake.model.vehicle import main

raise SystemExit(main())
