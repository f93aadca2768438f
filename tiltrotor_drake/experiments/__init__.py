"""Experiments on the closed loop: the scenario schema (:mod:`.scenarios`), running one
scenario (:mod:`.simulate`), metrics, figures, the Chapter 5 protocol (:mod:`.reproduce`),
Monte-Carlo sweeps on Dask (:mod:`.sweep`) and the sensor study."""
