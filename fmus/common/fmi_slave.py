"""FMI 2.0 co-simulation glue shared by both FMUs, on top of pythonfmu 0.7.

Written once and bundled into each FMU next to its physics (the Reference-FMUs'
``src/`` for Python): an FMU class only lists its variables in three small
tables and maps them to its physics in four methods (:meth:`CosimSlave._build`,
``_initialize``, ``_step`` and the physics state pair).

What the pythonfmu 0.7 runtime does with Python code decides the error handling:

- A Python exception that escapes a callback becomes ``fmi2Fatal``, and the
  runtime releases the Python instance while keeping its pointer: the next call
  on that instance, or freeing it, can crash the host. So no exception leaves
  this class.
- ``do_step`` returning ``False`` is reported as ``fmi2Discard``; every other
  callback can only report ``fmi2OK``. Python code cannot produce ``fmi2Error``.
- Messages from :meth:`Fmi2Slave.log` reach the host's logger (with their
  status) only when logging is on (``loggingOn`` at instantiation or
  ``fmi2SetDebugLogging``).

Hence: a bad input, parameter or road file is logged as an error naming the
variable, the value and the time, the instance enters its error state and every
later ``doStep`` returns ``fmi2Discard`` with a log line ("refusing"), so a
master stops cleanly. An error found by ``exitInitializationMode`` (where only
``fmi2OK`` can be returned) is logged there, the outputs become NaN, and the
first ``doStep`` is refused. A step whose Newton iteration does not converge is
discarded with the state kept at the step's start: a smaller step may succeed.
Restoring an FMU state taken before an error leaves the error state.

Outputs asked for in Initialization Mode are computed from the values set so
far, as ``exitInitializationMode`` would (FMI 2.0's InitialUnknowns), so a tool
that exchanges them before exiting starts consistently.

FMU states are complete: the variable values, the physics state (copies, or
values never changed in place), the mode and the data read at initialization (the
road profile), so a state restores bit for bit, also into a fresh instance after
serialization. Serialized states are JSON plus raw array bytes: no pickle, nothing
executed.

The per-step calls (``set_real`` of inputs, ``do_step``, ``get_real``) take the
shortest path: the physics hooks take and return plain lists in the variable
tables' order, and the finiteness of inputs and outputs is one test of their sum
(names are looked up only when it fails).
"""

from __future__ import annotations

import _thread
import math
import os
from math import isfinite
from typing import Any, ClassVar
from xml.etree import ElementTree
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import (
    DefaultExperiment,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Status

from .errors import ConvergenceError
from .fmu_state import decode_state, encode_state

__all__ = ["CosimSlave", "DefaultExperiment", "variable_table"]

# Instance modes (FMI 2.0 co-simulation state machine, as far as it matters here).
INSTANTIATED, INITIALIZATION, STEPPING, FAILED = "instantiated", "initialization", "step", "error"

# Exponents of the SI base units (kg, m, s) of every unit the FMUs use.
UNITS: dict[str, dict[str, int]] = {
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "1/s": {"s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "m2": {"m": 2},
    "m4": {"m": 4},
    "kg/m3": {"kg": 1, "m": -3},
    "kg.m2": {"kg": 1, "m": 2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
}

# Relative tolerance on the communication point a master passes to doStep.
TIME_TOLERANCE = 1e-9

_PY_TYPES = {float: "Real", int: "Integer", str: "String"}
# What an FMU state holds, in the order of its in-process tuple (CosimSlave._get_fmu_state).
_STATE_FIELDS = ("values", "mode", "failure", "times", "build", "resources", "physics")
_FMI_VARIABLES = {"Real": Real, "Integer": Integer, "String": String}


class Variable:
    """One row of an FMU's variable table."""

    __slots__ = ("name", "causality", "type", "start", "unit", "description")

    def __init__(self, name: str, causality: str, type_: str, start, unit: str, description: str):
        self.name, self.causality, self.type = name, causality, type_
        self.start, self.unit, self.description = start, unit, description


def variable_table(parameters, inputs, outputs) -> tuple[Variable, ...]:
    """Rows ``(name, start, unit, description)`` for parameters and inputs (the start
    value's Python type gives the FMI type) and ``(name, type, unit, description)``
    for outputs, which are calculated at initialization and have no start value."""
    rows = []
    for causality, table in (("parameter", parameters), ("input", inputs)):
        for name, start, unit, description in table:
            rows.append(Variable(name, causality, _PY_TYPES[type(start)], start, unit, description))
    for name, type_, unit, description in outputs:
        rows.append(Variable(name, "output", _PY_TYPES[type_], None, unit, description))
    return tuple(rows)


class CosimSlave(Fmi2Slave):
    """An FMU over its physics: variables from a table, errors as statuses, states.

    Subclasses set ``MODEL_IDENTIFIER``, ``PARAMETERS``, ``INPUTS``, ``OUTPUTS``
    and implement the physics hooks below. Values live in one list indexed by
    value reference (parameters, then inputs, then outputs), so that the
    per-step ``fmi2GetReal``/``fmi2SetReal`` cost stays small.
    """

    MODEL_IDENTIFIER: ClassVar[str] = ""
    PARAMETERS: ClassVar[tuple] = ()
    INPUTS: ClassVar[tuple] = ()
    OUTPUTS: ClassVar[tuple] = ()
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # modelIdentifier, FMU file name and binary name all come from modelName.
        self.modelName = self.MODEL_IDENTIFIER
        self._table = variable_table(self.PARAMETERS, self.INPUTS, self.OUTPUTS)
        n_par, n_in = len(self.PARAMETERS), len(self.INPUTS)
        self._input_slice = slice(n_par, n_par + n_in)
        self._output_slice = slice(n_par + n_in, len(self._table))
        self._input_names = tuple(v.name for v in self._table[self._input_slice])
        self._output_names = tuple(v.name for v in self._table[self._output_slice])
        self._n_outputs = len(self._output_names)
        self._values: list[Any] = [
            v.start if v.start is not None else (0 if v.type == "Integer" else 0.0)
            for v in self._table
        ]
        self._types = {t: frozenset(i for i, v in enumerate(self._table) if v.type == t)
                       for t in _FMI_VARIABLES}
        self._real_inputs = frozenset(i for i in range(len(self._table))[self._input_slice]
                                      if self._table[i].type == "Real")
        self._output_vrs = frozenset(range(len(self._table))[self._output_slice])
        self._reals = self._types["Real"]
        # All the inputs, or all the outputs, in order (what a master sets and gets every
        # step): one slice when all are Real.
        every = range(len(self._table))
        inputs, outputs = every[self._input_slice], every[self._output_slice]
        self._all_inputs = list(inputs) if self._reals.issuperset(inputs) else None
        self._all_outputs = list(outputs) if self._reals.issuperset(outputs) else None
        self._n_parameters = n_par
        for vr, row in enumerate(self._table):
            self.register_variable(self._fmi_variable(vr, row), nested=False)
        self._mode = INSTANTIATED
        self._failure = ""  # the first error, repeated when refusing to step
        self._start_time = 0.0
        self._stop_time: float | None = None
        self._time = 0.0  # communication point the next doStep must start from
        self._resources: dict[str, Any] = {}
        self._build_token: object | None = None  # identifies the built physics
        self._build_key: tuple | None = None  # the parameters and times it was built for
        self._stale = True  # Initialization Mode: a value changed since outputs were made
        self._use_described_starts()

    def _use_described_starts(self) -> None:
        """Take the parameters' start values from the FMU's own modelDescription.xml.

        They are the table's in an FMU as built; a copy configured for a system
        (the FMUs inside ``CBV.ssp``) carries that system's values there, so that a
        host which sets no parameters (ecos without ``--parameterSet``) runs the
        system as described. The file sits beside ``resources/``, where a host may
        not have unpacked it (fmpy's ``simulate_fmu`` unpacks only ``binaries/`` and
        ``resources/``), so a configured copy also holds it as
        ``resources/modelDescription.xml``. With neither (the builder's own
        instance) the table stands."""
        if not isinstance(self.resources, str) or not self.resources:
            return
        folder = self.resources.rstrip("/\\")
        for path in (os.path.join(os.path.dirname(folder), "modelDescription.xml"),
                     os.path.join(folder, "modelDescription.xml")):
            try:
                root = ElementTree.parse(path).getroot()
                break
            except (OSError, ElementTree.ParseError):
                continue
        else:
            return
        convert = {"Real": float, "Integer": int, "String": str}
        index = {v.name: vr for vr, v in enumerate(self._table) if v.causality == "parameter"}
        for variable in root.iter("ScalarVariable"):
            vr = index.get(variable.get("name", ""))
            if vr is None:
                continue
            row = self._table[vr]
            typed = variable.find(row.type)
            start = None if typed is None else typed.get("start")
            # pythonfmu writes Reals with 16 digits, which need not round-trip: a start
            # that is the table's so written is the table's, exactly.
            if start is None or row.type == "Real" and start == f"{row.start:.16g}":
                continue
            try:
                self._values[vr] = convert[row.type](start)
            except ValueError:
                self._fail(f"modelDescription.xml gives {row.name} the start value {start!r}, "
                           f"which is not a {row.type}")

    # -- physics hooks (subclasses) ------------------------------------------------
    def _build(self, p: dict[str, Any], resources: dict[str, Any] | None) -> dict[str, Any]:
        """Make the physics from the parameters ``p``; return the data read on the way
        (a road profile, say) that a restore in a fresh instance needs. With
        ``resources`` given, use them instead of reading anything."""
        raise NotImplementedError

    def _initialize(self, inputs: list) -> list:
        """Set the physics' state at the start time; return the outputs. Inputs and
        outputs are lists of the values in the order of ``INPUTS`` and ``OUTPUTS``."""
        raise NotImplementedError

    def _step(self, t: float, dt: float, inputs: list) -> list:
        """One communication step from ``t`` with the inputs as step-end values (lists
        as for :meth:`_initialize`)."""
        raise NotImplementedError

    def _physics_state(self) -> dict[str, Any]:
        raise NotImplementedError

    def _set_physics_state(self, state: dict[str, Any]) -> None:
        raise NotImplementedError

    # -- variables -----------------------------------------------------------------
    def _fmi_variable(self, vr: int, row: Variable):
        values = self._values
        kwargs: dict[str, Any] = {"description": row.description or None}
        # Only Reals may be continuous; parameters are fixed once initialized.
        varying = Fmi2Variability.continuous if row.type == "Real" else Fmi2Variability.discrete
        if row.causality == "parameter":
            kwargs.update(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                          initial=Fmi2Initial.exact, start=row.start)
        elif row.causality == "input":
            kwargs.update(causality=Fmi2Causality.input, variability=varying, start=row.start)
        else:
            kwargs.update(causality=Fmi2Causality.output, variability=varying,
                          initial=Fmi2Initial.calculated)
        return _FMI_VARIABLES[row.type](
            row.name,
            getter=lambda: values[vr],
            setter=lambda value: self._set(vr, value),
            **kwargs,
        )

    def parameters(self) -> dict[str, Any]:
        return {v.name: self._values[i] for i, v in enumerate(self._table)
                if v.causality == "parameter"}

    def _set(self, vr: int, value) -> None:
        row = self._table[vr]
        if row.causality == "output":
            raise _Refused(f"{row.name} is an output and cannot be set (value {value!r})")
        if row.causality == "parameter" and self._mode in (STEPPING, FAILED):
            raise _Refused(
                f"parameter {row.name} is fixed after initialization "
                f"(set to {value!r} at t = {self._time:.9g} s)"
            )
        self._values[vr] = value
        self._stale = True

    def _setter(self, type_: str, function: str, vrs, values, convert) -> None:
        try:
            allowed = self._types[type_]
            for vr, value in zip(vrs, values, strict=True):
                if vr not in allowed:
                    raise _Refused(f"value reference {vr} is not a {type_} variable")
                self._set(vr, convert(value))
        except Exception as exc:  # noqa: BLE001 - never let an exception reach the runtime
            self._fail(f"{function}: {exc}")

    def _getter(self, type_: str, function: str, vrs) -> list:
        values = self._values
        try:
            if (self._mode == INITIALIZATION and self._stale
                    and not self._output_vrs.isdisjoint(vrs)):
                self._provisional_outputs()
            if self._types[type_].issuperset(vrs):
                return [values[vr] for vr in vrs]
            bad = [vr for vr in vrs if vr not in self._types[type_]]
            raise _Refused(f"value references {bad} are not {type_} variables")
        except Exception as exc:  # noqa: BLE001
            self._fail(f"{function}: {exc}")
            default = {"Real": math.nan, "Integer": 0, "String": ""}[type_]
            return [default] * len(vrs)

    # The runtime calls these with lists; they replace pythonfmu's per-variable
    # getter loop (type checks once per call, no exception ever escapes).
    def get_real(self, vrs):
        if self._mode != INITIALIZATION:  # every step
            if vrs == self._all_outputs:
                return self._values[self._output_slice]
            if self._reals.issuperset(vrs):
                values = self._values
                return [values[vr] for vr in vrs]
        return self._getter("Real", "fmi2GetReal", vrs)

    def get_integer(self, vrs):
        return self._getter("Integer", "fmi2GetInteger", vrs)

    def get_string(self, vrs):
        return self._getter("String", "fmi2GetString", vrs)

    def get_boolean(self, vrs):
        self._fail(f"fmi2GetBoolean: this FMU has no Boolean variables (asked for {list(vrs)})")
        return [False] * len(vrs)

    def set_real(self, vrs, values):
        if vrs == self._all_inputs:  # every step: inputs are always allowed
            self._values[self._input_slice] = values
            self._stale = True
            return
        if self._real_inputs.issuperset(vrs):
            stored = self._values
            for vr, value in zip(vrs, values):  # noqa: B905 - the runtime passes equal lengths
                stored[vr] = value
            self._stale = True
            return
        self._setter("Real", "fmi2SetReal", vrs, values, float)

    def set_integer(self, vrs, values):
        self._setter("Integer", "fmi2SetInteger", vrs, values, int)

    def set_string(self, vrs, values):
        self._setter("String", "fmi2SetString", vrs, values, str)

    def set_boolean(self, vrs, values):
        self._fail(f"fmi2SetBoolean: this FMU has no Boolean variables (asked for {list(vrs)})")

    # -- life cycle ----------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        try:
            self._start_time = float(start_time)
            self._time = self._start_time
            self._stop_time = None if stop_time is None else float(stop_time)
            self._stale = True
        except Exception as exc:  # noqa: BLE001
            self._fail(f"fmi2SetupExperiment: {exc}")

    def enter_initialization_mode(self):
        if self._mode == INSTANTIATED:
            self._mode = INITIALIZATION

    def exit_initialization_mode(self):
        if self._mode == FAILED:
            return
        try:
            self._ensure_built()
            outputs = self._initialize(self._checked_inputs("exitInitializationMode"))
            self._write_outputs(outputs, self._start_time)
            self._time = self._start_time
            self._mode = STEPPING
        except Exception as exc:  # noqa: BLE001
            # Nothing valid to read: NaN rather than numbers a master could pass on.
            self._values[self._output_slice] = [
                math.nan if v.type == "Real" else 0 for v in self._table[self._output_slice]
            ]
            self._fail(f"exitInitializationMode at t = {self._start_time:.9g} s: {exc}")
        except KeyboardInterrupt:
            self._interrupted("exitInitializationMode")

    def _interrupted(self, where: str) -> bool:
        """Ctrl-C landed in this FMU's code (a Python host that does not defer it):
        the call stopped half-way, so the instance fails, and the interrupt goes back
        to the host, which would otherwise lose it (pythonfmu makes an exception that
        leaves the FMU fmi2Fatal and frees the instance)."""
        self._fail(f"{where}: interrupted (KeyboardInterrupt); the state is undefined, "
                   "restore a saved state or reset the instance")
        _thread.interrupt_main()  # the last statement: the host raises it, not this code
        return False

    def _ensure_built(self) -> None:
        """Build the physics unless it is built for these parameters and times already."""
        key = (tuple(self._values[:self._n_parameters]), self._start_time, self._stop_time)
        if self._build_token is None or key != self._build_key:
            self._resources = self._build(self.parameters(), None)
            self._build_token, self._build_key = object(), key

    def _provisional_outputs(self) -> None:
        """Outputs asked for in Initialization Mode (FMI 2.0 allows it: they are
        InitialUnknowns): what exitInitializationMode would make of the values set
        so far. A tool that exchanges them before exiting (libcosim does) then
        starts the bridge under the vehicle's load. Errors are left to
        exitInitializationMode, where parameters can no longer change."""
        self._stale = False
        try:
            self._ensure_built()
            outputs = self._initialize(self._checked_inputs("Initialization Mode"))
            self._write_outputs(outputs, self._start_time)
        except Exception as exc:  # noqa: BLE001
            self._values[self._output_slice] = [
                math.nan if v.type == "Real" else 0 for v in self._table[self._output_slice]
            ]
            self.log(f"{self.MODEL_IDENTIFIER}: outputs not available in Initialization Mode "
                     f"yet: {exc}", Fmi2Status.warning)

    def do_step(self, current_time, step_size):
        if self._mode != STEPPING:
            return self._refuse(current_time)
        try:
            if not (step_size > 0.0 and isfinite(step_size)):
                raise _Refused(f"communication step size {step_size!r} is not positive")
            if abs(current_time - self._time) > TIME_TOLERANCE * max(1.0, abs(self._time)):
                raise _Refused(
                    f"doStep from t = {current_time:.12g} s, but the FMU is at "
                    f"t = {self._time:.12g} s (restore a state to step again)"
                )
            end = current_time + step_size
            values = self._values
            inputs = values[self._input_slice]
            if not isfinite(sum(inputs)):  # one test for the common, all-finite case
                self._checked_inputs(f"doStep at t = {end:.9g} s")
            outputs = self._step(current_time, step_size, inputs)
            if len(outputs) == self._n_outputs and isfinite(sum(outputs)):
                values[self._output_slice] = outputs
            else:
                self._write_outputs(outputs, end)
            self._time = end
            return True
        except ConvergenceError as exc:
            self.log(
                f"doStep from t = {current_time:.9g} s by {step_size:.9g} s discarded: {exc}; "
                f"the state stays at t = {current_time:.9g} s, a smaller step may succeed",
                Fmi2Status.discard,
            )
            return False
        except Exception as exc:  # noqa: BLE001
            self._fail(f"doStep from t = {current_time:.9g} s by {step_size:.9g} s: {exc}")
            return False
        except KeyboardInterrupt:
            return self._interrupted(f"doStep from t = {current_time:.9g} s")

    def terminate(self):
        pass

    def _checked_inputs(self, where: str) -> list:
        """The inputs in ``INPUTS`` order, unless one is not finite."""
        inputs = self._values[self._input_slice]
        if not math.isfinite(sum(inputs)):  # one test for the common, all-finite case
            for name, value in zip(self._input_names, inputs, strict=True):
                if not math.isfinite(value):
                    raise _Refused(f"input {name} = {value!r} is not finite ({where})")
        return inputs

    def _write_outputs(self, outputs: list, t: float) -> None:
        """Take the physics' outputs, in ``OUTPUTS`` order; a wrong count is a bug."""
        if len(outputs) != len(self._output_names):
            raise RuntimeError(f"the physics gave {len(outputs)} outputs for "
                               f"{len(self._output_names)} output variables")
        if not math.isfinite(sum(outputs)):  # one test for the common, all-finite case
            for name, value in zip(self._output_names, outputs, strict=True):
                if not math.isfinite(value):
                    raise _Refused(f"output {name} = {value!r} at t = {t:.9g} s is not finite")
        self._values[self._output_slice] = outputs

    def _fail(self, message: str) -> None:
        """Enter the error state: log, and refuse to step from now on."""
        if not self._failure:
            self._failure = message
        self._mode = FAILED
        self.log(f"{self.MODEL_IDENTIFIER}: {message}", Fmi2Status.error)

    def _refuse(self, current_time) -> bool:
        if self._mode == FAILED:
            why = f"the instance failed earlier ({self._failure}); reset it or restore a state"
        else:
            why = "exitInitializationMode has not been called"
        self.log(f"{self.MODEL_IDENTIFIER}: refusing doStep at t = {current_time:.9g} s: {why}",
                 Fmi2Status.error)
        return False

    # -- FMU state -----------------------------------------------------------------
    # In process a state is a tuple of _STATE_FIELDS (an implicit master takes and
    # restores one every iteration: nothing is looked up by name); serialized, the
    # dict of them. "build" identifies the built physics, in-process only; the
    # resources are read-only arrays, shared, not copied.
    def _get_fmu_state(self):
        try:
            return (tuple(self._values), self._mode, self._failure,
                    (self._start_time, self._stop_time, self._time), self._build_token,
                    self._resources,
                    self._physics_state() if self._build_token is not None else None)
        except Exception as exc:  # noqa: BLE001
            self._fail(f"fmi2GetFMUstate: {exc}")
            return {"invalid": str(exc)}

    def _set_fmu_state(self, state):
        try:
            if type(state) is not tuple or len(state) != len(_STATE_FIELDS):
                why = (state.get("invalid", "a dict") if isinstance(state, dict)
                       else type(state).__name__)
                raise _Refused(f"not a state of this FMU ({why})")
            values, mode, failure, times, build, resources, physics = state
            if len(values) != len(self._values):
                raise _Refused("the state belongs to an FMU with other variables")
            self._values[:] = values
            if physics is None:
                self._build_token = None  # taken before initialization
            else:
                if self._build_token is None or build is not self._build_token:
                    # A state of other physics (deserialized, or of another instance):
                    # rebuild from its parameters and its data, not from files.
                    self._build(self.parameters(), resources)
                    self._build_token = object()
                    self._build_key = (tuple(self._values[:self._n_parameters]), *times[:2])
                self._set_physics_state(physics)
            self._resources = resources
            self._mode, self._failure = mode, failure
            self._start_time, self._stop_time, self._time = times
        except Exception as exc:  # noqa: BLE001
            self._fail(f"fmi2SetFMUstate: {exc}")

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        try:
            if type(state) is tuple:
                state = dict(zip(_STATE_FIELDS, state, strict=True))
            return encode_state(state)
        except Exception as exc:  # noqa: BLE001 - an invalid state deserializes as such
            return encode_state({"invalid": f"cannot serialize: {exc}"})

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        try:
            state = decode_state(data)
            if isinstance(state, dict) and set(state) == set(_STATE_FIELDS):
                return tuple(state[name] for name in _STATE_FIELDS)
            if isinstance(state, dict) and "invalid" in state:
                return state
            return {"invalid": "not a state of this FMU"}
        except Exception as exc:  # noqa: BLE001
            return {"invalid": f"cannot deserialize: {exc}"}

    # -- model description -----------------------------------------------------------
    def to_xml(self, model_options=None) -> Element:
        """pythonfmu's description plus units and the full ModelStructure.

        Outputs change only in doStep (and initialization), never when an input is
        set: no direct feedthrough (``dependencies=""``). Every output is computed
        at initialization, so each is an InitialUnknown depending on all knowns.
        """
        root = super().to_xml(model_options or {})
        units = sorted({v.unit for v in self._table if v.unit})
        if units:
            definitions = Element("UnitDefinitions")
            for unit in units:
                base = {k: str(e) for k, e in UNITS[unit].items()}
                SubElement(SubElement(definitions, "Unit", name=unit), "BaseUnit", base)
            position = list(root).index(root.find("CoSimulation")) + 1
            root.insert(position, definitions)
        for element, row in zip(root.find("ModelVariables"), self._table, strict=True):
            if row.unit:
                element.find(row.type).set("unit", row.unit)
        structure = root.find("ModelStructure")
        structure.clear()
        indices = [str(i + 1) for i in range(len(self._table))[self._output_slice]]
        outputs = SubElement(structure, "Outputs")
        initial = SubElement(structure, "InitialUnknowns")
        for index in indices:
            SubElement(outputs, "Unknown", index=index, dependencies="")
            SubElement(initial, "Unknown", index=index)
        return root


class _Refused(Exception):
    """A request the FMU rejects (the message names the variable and the value)."""
