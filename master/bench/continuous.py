"""Cost of the continuous bridge (MODEL.md section 13): a Bridge doStep with modes from
the FE analysis or from a modes file against one with the exact sines, alternated in
one run, and the eigen-analysis of a three-span deck at initialization."""

from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract

from cbv_cosim.bench.fmus import DT, STEPS, WARMUP, _bridge_inputs, _instance, _step_cost
from cbv_cosim.bridge.continuous import Deck, fe_beam, write_modes_file

THREE_SPANS = (20.0, 30.0, 20.0)
EI, MU = 27.5e9 * 0.12, 2400.0 * 2.0  # the paper's section (MODEL.md section 10)


def eigen_analysis_seconds(repeats: int = 3) -> float:
    """Median wall time of the FE modes of the three-span deck, 5 modes, converged."""
    deck = Deck.uniform(THREE_SPANS, EI, MU)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fe_beam(deck, 5)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def continuous_step_ratios(fmu_dir: Path, repeats: int = 5) -> dict[str, float]:
    """Cost of a Bridge.fmu step (setReal, doStep, getReal of the contact and sensor)
    with the FE modes and with a modes file of the three-span deck, each over the
    cost with the exact sines of one span; fresh instances each round, the three
    alternated, ratios of the medians."""
    work = Path(tempfile.mkdtemp(prefix="cbv-bench-continuous-"))
    try:
        fe = fe_beam(Deck.uniform(THREE_SPANS, EI, MU), 5)
        x = np.linspace(0.0, sum(THREE_SPANS), 1401)
        modes_file = work / "modes.csv"
        write_modes_file(modes_file, x, fe.shapes(x)[0], fe.frequencies_hz, fe.modal_mass)
        deck = {"length": sum(THREE_SPANS), "spans": " ".join(map(str, THREE_SPANS))}
        setups = {"sine": {}, "fe": deck, "file": {**deck, "modes_file": str(modes_file)}}
        t = DT * np.arange(1, STEPS + WARMUP + 1)
        inputs = _bridge_inputs(t)
        outputs = [f"contact[1].{n}" for n in ("w", "slope", "w_rate", "slope_rate")]
        outputs += ["sensor.w", "sensor.v", "sensor.a"]
        folder = extract(str(Path(fmu_dir) / "Bridge.fmu"), unzipdir=str(work / "Bridge"))
        costs: dict[str, list[float]] = {key: [] for key in setups}
        for r in range(repeats):
            for key, parameters in setups.items():
                slave, variables = _instance(Path(fmu_dir) / "Bridge.fmu", work / f"{key}{r}",
                                             {"n_modes": 5, **parameters}, unzipped=folder)
                costs[key].append(_step_cost(slave, variables, inputs, outputs))
                slave.terminate()
                slave.freeInstance()
        sine = statistics.median(costs["sine"])
        return {key: statistics.median(costs[key]) / sine for key in ("fe", "file")}
    finally:
        shutil.rmtree(work, ignore_errors=True)


__all__ = ["continuous_step_ratios", "eigen_analysis_seconds"]
