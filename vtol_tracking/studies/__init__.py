"""Studies over many closed-loop runs: the Monte Carlo convergence study and the comparison
against the geometric baselines (``vtol-tracking montecarlo``, ``vtol-tracking compare``).

Both run the batched form of the law and plant (:mod:`vtol_tracking.core.batch`) and write
JSON, CSV and (with matplotlib, ``pip install vtol_tracking[plot]``) PNG figures.
"""
