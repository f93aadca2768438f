"""The Chapter 5 protocol by job: the dissertation's tables (:mod:`.dissertation`), the runs
(:mod:`.runs`), the γ static floor (:mod:`.floor`), the claims and their verdicts (:mod:`.claims`),
the figures (:mod:`.figures`), the report (:mod:`.report`) and the command line (:mod:`.cli`).

:mod:`tiltrotor_drake.experiments.reproduce` gathers their public names.
"""
