"""One FMU instance driven through fmpy's FMI 2.0 API, with the few calls the
master makes every step kept cheap (preallocated ctypes buffers).

The runner knows FMI: value references, types, states, status codes and log
messages. It knows nothing of what the variables mean.
"""

from __future__ import annotations

from ctypes import byref
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2FMUstate,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
)

from cbv_cosim.errors import InputError, RunError, one_line

_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


class FMUError(RunError):
    """An FMU returned an error status; the message carries the FMU's own log."""


class _Signals:
    """A fixed set of Real (or Integer) variables read or written in one call."""

    def __init__(self, runner: FmuRunner, names: list[str], ctype=fmi2Real):
        self.names = list(names)
        n = len(self.names)
        self.n = n
        self.vr = (fmi2ValueReference * n)(*(runner.vr(name) for name in self.names))
        self.buffer = (ctype * n)()
        self.view = np.ctypeslib.as_array(self.buffer)


class FmuRunner:
    """Instantiate, parameterize and step one co-simulation FMU."""

    def __init__(
        self, fmu_path: str | Path, instance_name: str, unzip_dir: str | Path | None = None
    ):
        self.path = Path(fmu_path)
        self.instance_name = instance_name
        self.messages: list[tuple[int, str]] = []
        try:
            self.description = read_model_description(str(self.path))
            self.variables = {v.name: v for v in self.description.modelVariables}
            self.unzip_dir = extract(
                str(self.path), unzipdir=None if unzip_dir is None else str(unzip_dir)
            )
            self.fmu = FMU2Slave(
                guid=self.description.guid,
                unzipDirectory=self.unzip_dir,
                modelIdentifier=self.description.coSimulation.modelIdentifier,
                instanceName=instance_name,
            )
            self._callbacks = self._make_callbacks()
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:  # noqa: BLE001 - a broken FMU fails in many ways
            log = self.last_error()
            raise InputError(f"{self.path}: cannot be loaded ({one_line(exc) or type(exc).__name__}"
                             f"{'; ' + log if log else ''})") from None
        self.component = self.fmu.component
        # The calls made every iteration go to the C functions directly: fmpy's
        # checking wrapper costs as much as a bridge step's arithmetic. Statuses
        # are checked here instead (_check).
        raw = self.fmu._functions
        self._set_real = raw["fmi2SetReal"]
        self._get_real = raw["fmi2GetReal"]
        self._get_integer = raw["fmi2GetInteger"]
        self._do_step = raw["fmi2DoStep"]
        self._get_state = raw["fmi2GetFMUstate"]
        self._set_state = raw["fmi2SetFMUstate"]
        self._free_state = raw["fmi2FreeFMUstate"]
        self.time = 0.0

    # -- logging -----------------------------------------------------------------
    def _make_callbacks(self) -> fmi2CallbackFunctions:
        def logger(env, instance, status, category, message):
            text = message.decode("utf-8", "replace") if message else ""
            self.messages.append((int(status), text))
            del self.messages[:-200]

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        return callbacks

    def last_error(self) -> str:
        """The FMU's latest message at warning level or above, if any."""
        for status, text in reversed(self.messages):
            if status >= 1:
                return text
        return self.messages[-1][1] if self.messages else ""

    def error(self, exc: FMICallException, time: float | None = None) -> FMUError:
        status = _STATUS[exc.status] if 0 <= exc.status < len(_STATUS) else str(exc.status)
        when = "" if time is None else f" at t = {time:.9g} s"
        log = self.last_error()
        detail = f": {log}" if log else ""
        return FMUError(
            f"{self.instance_name}: {exc.function} returned {status}{when}{detail}", time
        )

    # -- variables ---------------------------------------------------------------
    def vr(self, name: str) -> int:
        try:
            return self.variables[name].valueReference
        except KeyError:
            raise FMUError(f"{self.instance_name}: no variable named {name!r}") from None

    def signals(self, names: list[str]) -> _Signals:
        return _Signals(self, names)

    def integer_signals(self, names: list[str]) -> _Signals:
        return _Signals(self, names, fmi2Integer)

    def set_parameters(self, values: dict[str, object]) -> None:
        """Set parameters by name, each with the FMI type its variable declares."""
        try:
            for name, value in values.items():
                var = self.variables.get(name)
                if var is None:
                    raise FMUError(f"{self.instance_name}: no variable named {name!r}")
                vr = [var.valueReference]
                if var.type == "Real":
                    self.fmu.setReal(vr, [float(value)])
                elif var.type == "Integer":
                    self.fmu.setInteger(vr, [int(value)])
                elif var.type == "Boolean":
                    self.fmu.setBoolean(vr, [bool(value)])
                else:
                    self.fmu.setString(vr, [str(value)])
        except FMICallException as exc:
            raise self.error(exc, 0.0) from None

    def _check(self, function: str, status: int, time: float | None = None) -> None:
        if status > 1:  # above fmi2Warning
            raise self.error(FMICallException(function, status), time)

    def write(self, signals: _Signals, values) -> None:
        signals.view[:] = values
        status = self._set_real(self.component, signals.vr, signals.n, signals.buffer)
        if status > 1:
            self._check("fmi2SetReal", status)

    def read(self, signals: _Signals) -> np.ndarray:
        status = self._get_real(self.component, signals.vr, signals.n, signals.buffer)
        if status > 1:
            self._check("fmi2GetReal", status)
        return signals.view.copy()

    def read_integers(self, signals: _Signals) -> np.ndarray:
        status = self._get_integer(self.component, signals.vr, signals.n, signals.buffer)
        if status > 1:
            self._check("fmi2GetInteger", status)
        return signals.view.copy()

    # -- life cycle ----------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        try:
            self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        except FMICallException as exc:
            raise self.error(exc, start_time) from None
        self.time = start_time

    def enter_initialization(self) -> None:
        try:
            self.fmu.enterInitializationMode()
        except FMICallException as exc:
            raise self.error(exc, self.time) from None

    def exit_initialization(self) -> None:
        try:
            self.fmu.exitInitializationMode()
        except FMICallException as exc:
            raise self.error(exc, self.time) from None

    def do_step(self, t: float, dt: float) -> None:
        status = self._do_step(self.component, t, dt, 1)
        if status > 1:
            self._check("fmi2DoStep", status, t + dt)

    def get_state(self):
        state = fmi2FMUstate()
        self._check("fmi2GetFMUstate", self._get_state(self.component, byref(state)))
        return state

    def set_state(self, state) -> None:
        status = self._set_state(self.component, state)
        if status > 1:
            self._check("fmi2SetFMUstate", status)

    def free_state(self, state) -> None:
        self._check("fmi2FreeFMUstate", self._free_state(self.component, byref(state)))

    def close(self) -> None:
        """Terminate and free the instance; never raises (used on error paths)."""
        for call in (self.fmu.terminate, self.fmu.freeInstance):
            try:
                call()
            except Exception:  # noqa: BLE001 - the instance may already be unusable
                pass
