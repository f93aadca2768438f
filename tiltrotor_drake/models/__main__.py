"""``python -m tiltrotor_drake.models [path]``: rewrite the SDF of the default parameters."""

from tiltrotor_drake.models.vehicle import main

raise SystemExit(main())
