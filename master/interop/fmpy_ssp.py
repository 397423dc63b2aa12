"""Running ``CBV.ssp`` in fmpy's own SSP simulator (``fmpy.ssp.simulation``).

fmpy 0.3's ``simulate_ssp`` reads and validates the SSD but leaves two things to
its caller (see FMPy issue #234): it does not apply the SSD's parameter
bindings, only a ``parameter_set`` argument whose names are hierarchical
(``vehicle.m_v``), and it sets Real, Integer and Boolean values only, raising
``Unsupported type: String`` for the vehicle's ``tire_model``, ``road_file``,
``initial_state`` and ``direction``. :func:`ssp_parameter_set` gives the first from the package's
own ``.ssv`` files; :func:`string_parameters` adds the second for the duration
of a ``with`` block. Nothing else of fmpy's algorithm is changed.

The package as ``cbv build`` writes it needs neither: its FMUs are configured
with the system's values as start values (:func:`.system_files.configured_fmu`).
These serve a package whose ``.ssv`` files were edited afterwards.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from fmpy.ssp import simulation
from fmpy.ssp.ssd import Parameter, ParameterSet, find_components, read_ssd


def ssp_parameter_set(ssp_path: str | Path) -> ParameterSet:
    """The package's component parameter bindings as one fmpy ``ParameterSet``.

    Reads ``SystemStructure.ssd`` and its ``.ssv`` files with fmpy, which
    validates both against the SSP 1.0 schemas; each parameter is named
    ``<component>.<prefix><name>``, as ``simulate_ssp`` expects.
    """
    ssd = read_ssd(str(ssp_path), validate=True)
    out = ParameterSet(name=ssd.name)
    for component in find_components(ssd.system):
        for binding in component.parameterBindings:
            prefix = binding.prefix or ""
            for parameter_set in binding.parameterValues:
                for p in parameter_set.parameters:
                    out.parameters.append(Parameter(
                        name=f"{component.name}.{prefix}{p.name}", type=p.type, value=p.value))
    return out


@contextmanager
def string_parameters() -> Iterator[None]:
    """Let ``simulate_ssp`` set String variables (``fmi2SetString``) inside the block."""
    original = simulation.set_value

    def set_value(component, name, value):
        variable = component.variables[name]
        if variable.type == "String":
            component.fmu.setString([variable.valueReference], [str(value)])
        else:
            original(component, name, value)

    simulation.set_value = set_value
    try:
        yield
    finally:
        simulation.set_value = original


__all__ = ["ssp_parameter_set", "string_parameters"]
