"""Reference results of the two FMUs, shipped beside them as the Modelica
Reference-FMUs ship ``BouncingBall_ref.csv``: a run of each FMU alone, made with
``fmpy.simulate_fmu`` as any FMI tool would run it, so that a user of another
tool can check the FMU against it.

- ``vehicle_tire/VehicleTire_ref.csv``: NSST on ``harmonic_road.csv`` (written
  beside it), rigid bridge (inputs 0), 1 s in steps of 1 ms, every 10th step.
- ``bridge/Bridge_ref.csv``: the undamped bridge under the PT1 vehicle's weight
  crossing at 20 m/s, 1.25 s in steps of 1 ms, every 5th step. Inputs are the
  step-end values (MODEL.md section 8): the signal sampled at a communication
  point ``t`` is the contact at ``t + dt``.

``python -m cbv_cosim.reference_results [DIR]`` rewrites them (into the
package folders by default, i.e. ``fmus/`` in a checkout).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

from cbv_cosim.fmu_build.builder import build_fmus, package_dir

DT = 1e-3
# The grid is offset by a quarter cell from the contact's 5 mm steps: x_c never
# lands on a grid point, where the road's slope (and so the damper force) jumps
# and the result would hang on the last bit of x_c.
ROAD = {"amplitude": 1e-3, "wavelength": 1.0, "x0": -0.5025, "x1": 6.0075, "dx": 0.01}
VEHICLE = {"tire_model": "NSST", "stop_time": 1.0, "every": 10}
BRIDGE = {"speed": 20.0, "force": (4.8e4 + 1.2e4) * 9.81, "stop_time": 1.25, "every": 5}


def write_harmonic_road(path: Path) -> Path:
    """``z = a sin(2 pi x / lambda)`` on a grid of ``dx``, compact but exact to 1e-12 m."""
    r = ROAD
    n = int(round((r["x1"] - r["x0"]) / r["dx"]))
    x = r["x0"] + r["dx"] * np.arange(n + 1)
    z = r["amplitude"] * np.sin(2.0 * np.pi * x / r["wavelength"])
    lines = ["x,z", *(f"{xi:.4f},{zi:.12g}" for xi, zi in zip(x, z, strict=True))]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)


def vehicle_reference(fmu: Path, road_file: Path) -> np.ndarray:
    """The VehicleTire run of ``VehicleTire_ref.csv`` (every step)."""
    return simulate_fmu(
        str(fmu), stop_time=VEHICLE["stop_time"], output_interval=DT,
        start_values={"tire_model": VEHICLE["tire_model"], "road_file": str(road_file)},
    )


def bridge_reference(fmu: Path) -> np.ndarray:
    """The Bridge run of ``Bridge_ref.csv`` (every step)."""
    b = BRIDGE
    t = DT * np.arange(int(round(b["stop_time"] / DT)) + 1)
    signals = np.zeros(t.size, dtype=[("time", float), ("contact[1].x", float),
                                      ("contact[1].v", float), ("contact[1].Fz", float),
                                      ("contact[1].My", float)])
    signals["time"] = t
    signals["contact[1].x"] = b["speed"] * (t + DT)  # step-end values
    signals["contact[1].v"] = b["speed"]
    signals["contact[1].Fz"] = b["force"]
    return simulate_fmu(
        str(fmu), stop_time=b["stop_time"], output_interval=DT, input=signals,
        start_values={"damping_ratio": 0.0},
    )


def read_reference(path: Path) -> np.ndarray:
    """A ``*_ref.csv`` as a structured array (column names as in the FMU)."""
    with open(path, encoding="utf-8") as fh:
        names = [n.strip().strip('"') for n in fh.readline().split(",")]
        data = np.loadtxt(fh, delimiter=",", ndmin=2)
    out = np.zeros(data.shape[0], dtype=[(n, float) for n in names])
    for j, name in enumerate(names):
        out[name] = data[:, j]
    return out


def _write_csv(path: Path, result: np.ndarray, every: int) -> Path:
    rows = result[::every]
    names = result.dtype.names
    lines = [",".join(f'"{n}"' for n in names)]
    lines += [",".join(f"{float(row[n]):.12g}" for n in names) for row in rows]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)


def write_reference_results(
    out_dir: Path | None = None, fmu_dir: Path | None = None
) -> dict[str, Path]:
    """Run both references and write them; ``{file name: path}``.

    ``out_dir`` holds ``vehicle_tire/`` and ``bridge/`` (default: the installed
    package folders); ``fmu_dir`` the FMUs (default: built into a temporary folder).
    """
    def folder(name: str) -> Path:
        if out_dir is None:
            return package_dir(name)
        path = Path(out_dir) / name
        path.mkdir(parents=True, exist_ok=True)
        return path

    with tempfile.TemporaryDirectory(prefix="cbv-ref-") as work:
        if fmu_dir is None:
            fmu_dir = Path(work)
            build_fmus(fmu_dir)
        fmu_dir = Path(fmu_dir)
        vehicle_dir, bridge_dir = folder("vehicle_tire"), folder("bridge")
        road = write_harmonic_road(vehicle_dir / "harmonic_road.csv")
        written = {road.name: road}
        path = _write_csv(vehicle_dir / "VehicleTire_ref.csv",
                          vehicle_reference(fmu_dir / "VehicleTire.fmu", road), VEHICLE["every"])
        written[path.name] = path
        path = _write_csv(bridge_dir / "Bridge_ref.csv",
                          bridge_reference(fmu_dir / "Bridge.fmu"), BRIDGE["every"])
        written[path.name] = path
    return written


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    for path in write_reference_results(Path(argv[0]) if argv else None).values():
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
