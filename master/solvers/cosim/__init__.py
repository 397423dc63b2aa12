"""The co-simulation master: the FMU pair through fmpy (MODEL.md section 8).

:mod:`.master` is the time loop of a communication step, :mod:`.schemes` the
Gauss-Seidel and Jacobi evaluations of the coupling map, :mod:`.accelerations`
the fixed-point accelerations (Aitken, IQN-ILS) and :mod:`.fmu_runner` one FMU
instance through fmpy's FMI 2.0 API.
"""
