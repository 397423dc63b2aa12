"""Building the FMUs: pythonfmu's builder (:mod:`.builder`), the native layer that
lets hosts without Python run them (:mod:`.native`), the FMU cache a co-simulation
uses (:mod:`.cache`) and the FMUs' reference results (:mod:`.reference`)."""
