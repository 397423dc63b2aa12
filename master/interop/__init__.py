"""The FMU pair in other tools: SSP and OSP system files (:mod:`.system_files`) and
what fmpy's SSP simulator needs for a package with edited parameter sets
(:mod:`.fmpy_ssp`)."""
