"""Every Drake LeafSystem of the toolkit (plant, multibody twin, controllers, reference,
disturbances, sensors, estimator, link, Meshcat scene) and the one closed-loop builder
(:func:`~tiltrotor_drake.systems.closed_loop.MakeClosedLoopDiagram`)."""
