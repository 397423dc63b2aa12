"""The solvers of a scenario: the monolithic reference and the co-simulation master.

Both are steppers (:class:`~cbv_cosim.solvers.driver.Stepper`) run by the one
fixed-step loop of :mod:`.driver`, which records, reports progress, times and
assembles the :class:`~cbv_cosim.results.Results`.
"""
