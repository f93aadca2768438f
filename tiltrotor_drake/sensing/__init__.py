"""Sensing as plain math: sensor models (:mod:`.sensors`), the two-stage estimator
(:mod:`.estimation`) and the lossy link model (:mod:`.link`). The Drake systems that
sample them live in :mod:`tiltrotor_drake.systems`."""
