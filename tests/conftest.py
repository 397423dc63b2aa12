from __future__ import annotations

import pytest

from cbv_cosim.fmu_build.builder import build_fmus


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """A folder with VehicleTire.fmu and Bridge.fmu, built once per test run."""
    out = tmp_path_factory.mktemp("fmus")
    build_fmus(out)
    return out
