"""A half car and a quarter car in other tools: the system files of `cbv build
--scenario` for a HalfCar instance on contact points 1 and 2 and a VehicleTire on
point 3 of Bridge_K3, run by libcosim, against the master's explicit Jacobi on the
same FMUs (the conventions of tests/test_interop_traffic.py)."""

from __future__ import annotations

import pytest

# isort: split
from test_interop import _libcosim
from test_interop_traffic import _check, _libcosim_run

from cbv_cosim.api import run
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.interop.system_files import OSP_FILE, SSP_FILE, write_system_files
from cbv_cosim.scenario import scenario_from_dict
from cbv_cosim.system import coupled_system

STOP = 0.3
SCENARIO = {
    "road": {"type": "iso8608", "seed": 5},
    "simulation": {"stop_time": STOP},
    "coupling": {"method": "explicit", "scheme": "jacobi"},
    "vehicles": [
        {"type": "half_car", "speed": 10.0, "x_start": 6.0, "tire": {"model": "NSST"},
         "tire2": {"model": "NMST", "n_springs": 25}},
        {"speed": 20.0, "direction": "right-to-left", "tire": {"model": "RNMST",
                                                                "n_springs": 50}},
    ],
}


@pytest.fixture(scope="module")
def half_car_dir(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("half_car")
    ensure_fmus(out, contacts=3)
    written = write_system_files(out, scenario=scenario_from_dict(SCENARIO))
    assert {"ssp", "osp"} <= set(written)
    return out


@pytest.mark.parametrize("system_file", [OSP_FILE, SSP_FILE])
def test_libcosim_runs_a_half_car_as_the_master_explicit_jacobi(half_car_dir, system_file):
    scenario = scenario_from_dict(SCENARIO)
    master = run(scenario, fmu_dir=half_car_dir)
    system = coupled_system(scenario, [str(half_car_dir / "road.csv")] * 2)
    assert [i.model for i in system] == ["HalfCar", "VehicleTire", "Bridge_K3"]
    CosimExecution, CosimObserver = _libcosim()
    path = str(half_car_dir / system_file)
    execution = (CosimExecution.from_osp_config_file(path) if system_file == OSP_FILE
                 else CosimExecution.from_ssp_file(path))
    result = _libcosim_run(execution, CosimObserver, system, scenario.n_steps)
    reference = {name: master[name][1:] for name in master.columns}
    worst = _check(result, reference, system)
    print(f"libcosim ({system_file}) vs master explicit Jacobi, half car: {worst}")
