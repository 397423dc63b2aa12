"""The FMU instances of a :class:`~cbv_cosim.system.System`, connected: what a
coupling scheme steps, and the start that makes them consistent."""

from __future__ import annotations

import math

import numpy as np

from cbv_cosim.errors import RunError
from cbv_cosim.solvers.cosim.fmu_runner import FmuRunner
from cbv_cosim.system import Connection, System


class CouplingError(RunError):
    """The coupling iteration did not converge, or an FMU failed during the run."""


def _finite(values: np.ndarray, names: list[str], instance: str, t: float) -> np.ndarray:
    """The outputs, unless one is NaN or infinite: then stop before it spreads."""
    if not math.isfinite(values.sum()):
        bad = ", ".join(f"{n} = {v}" for n, v in zip(names, values, strict=True)
                        if not math.isfinite(v))
        raise CouplingError(f"non-finite output of the {instance} FMU at t = {t:.9g} s: {bad}", t)
    return values


def contiguous(positions: list[int]) -> np.ndarray | slice:
    """``positions`` as an index of the coupling vector: a slice where they are a run of
    consecutive positions (a view, cheaper than gathering, and the common case of one
    vehicle), else an index array."""
    if positions and positions == list(range(positions[0], positions[0] + len(positions))):
        return slice(positions[0], positions[0] + len(positions))
    return np.array(positions, dtype=np.intp)


class Coupled:
    """The runners of a system's instances and the signal sets the master exchanges:
    per instance, the inputs its connections feed and the outputs they carry away."""

    def __init__(self, system: System, runners: dict[str, FmuRunner]):
        self.system, self.runners = system, runners
        self._inputs = {i.name: runners[i.name].signals([c.input for c in system.inputs(i.name)])
                        for i in system}
        self._outputs = {i.name: runners[i.name].signals(
            [c.output for c in system.outputs(i.name)]) for i in system}
        # What a step of each instance touches, looked up once per call.
        self._stepping = {i.name: (runners[i.name], self._inputs[i.name], self._outputs[i.name])
                          for i in system}
        self._ordered = tuple(runners[i.name] for i in system)
        # The coupling vector y: every instance's coupled outputs, in system order; each
        # instance's inputs are read from it by index (its connections' sources).
        self.slots: dict[str, slice] = {}
        where: dict[Connection, int] = {}
        start = 0
        for instance in system:
            out = system.outputs(instance.name)
            self.slots[instance.name] = slice(start, start + len(out))
            where.update({c: start + k for k, c in enumerate(out)})
            start += len(out)
        self.size_all = start
        self.gather = {i.name: contiguous([where[c] for c in system.inputs(i.name)])
                       for i in system}

    def size(self, name: str) -> int:
        """How many coupling outputs instance ``name`` has."""
        return self._outputs[name].n

    def outputs(self, name: str) -> np.ndarray:
        return self.runners[name].read(self._outputs[name])

    def all_outputs(self) -> np.ndarray:
        """The coupling vector ``y`` as the instances' outputs are now."""
        return np.concatenate([self.outputs(i.name) for i in self.system])

    def indices(self, names) -> np.ndarray | slice:
        """The positions in ``y`` of the outputs of the instances ``names``, in order."""
        return contiguous([k for n in names for k in range(self.slots[n].start,
                                                             self.slots[n].stop)])

    def step_from(self, name: str, t: float, dt: float, y: np.ndarray) -> np.ndarray:
        """:meth:`step` with the inputs of ``name`` read from the coupling vector ``y``."""
        return self.step(name, t, dt, y[self.gather[name]])

    def step(self, name: str, t: float, dt: float, inputs: np.ndarray) -> np.ndarray:
        """Set the inputs of ``name``, advance it from ``t`` by ``dt``; its outputs."""
        runner, into, out = self._stepping[name]
        runner.write(into, inputs)
        runner.do_step(t, dt)
        return _finite(runner.read(out), out.names, name, t + dt)

    def initialize(self, stop_time: float) -> None:
        """Start the instances in system order (MODEL.md section 8): each leaves
        Initialization Mode with the outputs of those started before it as inputs
        (the bridge under the vehicle's initial load); then the remaining inputs."""
        order = {instance.name: k for k, instance in enumerate(self.system)}
        for instance in self.system:
            runner = self.runners[instance.name]
            runner.setup(0.0, stop_time)
            runner.set_parameters(instance.parameters)
            runner.enter_initialization()
            self._pass([c for c in self.system.inputs(instance.name)
                        if order[c.source] < order[instance.name]])
            runner.exit_initialization()
        self._pass([c for c in self.system.connections if order[c.source] > order[c.target]])

    def _pass(self, connections) -> None:
        """Copy each connection's output to its input (one read, one write per instance)."""
        targets: dict[str, list] = {}
        for c in connections:
            targets.setdefault(c.target, []).append(c)
        for target, into in targets.items():
            values = [self.runners[c.source].read(self.runners[c.source].signals([c.output]))[0]
                      for c in into]
            self.runners[target].write(self.runners[target].signals([c.input for c in into]),
                                       values)

    def save(self):
        return [runner.get_state() for runner in self._ordered]

    def restore(self, states) -> None:
        for runner, state in zip(self._ordered, states, strict=True):
            runner.set_state(state)

    def free(self, states) -> None:
        for runner, state in zip(self._ordered, states, strict=True):
            runner.free_state(state)


__all__ = ["Coupled", "CouplingError"]
