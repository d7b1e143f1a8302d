"""Plant parameters fitted to a logged run (``delta-cosim identify``), with confidence intervals, evaluations on
Dask.

A fit estimates parameters of the scenario's ``plant`` instance, by their FMU's own names (:mod:`.spec`), from
a log of the scenario's ``[metrics]`` signals (:mod:`.log`): ``closed_loop`` (output error: the scenario's
planner and controller drive the candidate plant, its angles and torques compared with the log's) or ``replay``
(the logged torques drive the plant alone over short windows restarted from the logged state). The residuals
are weighted by the noise levels, given or estimated; ``scipy.optimize.least_squares`` fits them within the
bounds, each candidate and each Jacobian column a co-simulation on a worker's host process, the tune study's
(:mod:`orchestrator.tools.tune.task`). The covariance gives the intervals (:mod:`.fit`).

The modules: :mod:`.log`, :mod:`.spec`, :mod:`.problem` (the fit prepared, a candidate's runs and residuals),
:mod:`.fit`, :mod:`.outputs` (identify.json, identified.toml), :mod:`.plot`, :mod:`.progress`, :mod:`.run`,
:mod:`.result` and :mod:`.command` (``delta-cosim identify``).
"""
