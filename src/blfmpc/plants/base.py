"""Plants (vehicle models) and fixed-step integrators.

A plant, in the style of python-control's nonlinear I/O systems, names its states and inputs
and gives ``rhs(t, x, u) -> dx/dt``; the closed loop (``blfmpc.sim.simulate``) integrates it with
the inputs held over each step. Its states include ``x``, ``y`` (inertial position, m) and
``psi`` (heading, rad). An optional inner loop turns the guidance command (v, omega) into the
plant's inputs; for the unicycle it is the identity. Plants are registered by name in
`PLANTS` (config group ``plant``); the unicycle of Eq. (1) is the default.
"""

from __future__ import annotations

import math
from typing import Callable, Protocol, Sequence

import numpy as np

from blfmpc.registry import Entry, registry

INTEGRATORS = ("euler", "rk4")


class Plant(Protocol):
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]

    def rhs(self, t: float, x: np.ndarray, u: Sequence[float]) -> np.ndarray: ...

    def initial_state(self, start: tuple[float, float, float]) -> np.ndarray: ...


class InnerLoop(Protocol):
    def reset(self) -> None: ...

    def inputs(self, t: float, x: np.ndarray, command: tuple[float, float]) -> Sequence[float]: ...


def unicycle_rhs(state: np.ndarray, v: float, omega: float) -> np.ndarray:
    """Eq. (1): (xdot, ydot, psidot) = (v cos psi, v sin psi, omega); state = (x, y, psi)."""
    psi = state[2]
    return np.array([v * math.cos(psi), v * math.sin(psi), omega])


class Unicycle:
    """The ASV kinematics of Eq. (1): states (x, y, psi), inputs (v, omega)."""

    state_names = ("x", "y", "psi")
    input_names = ("v", "omega")
    footprint_radius = 0.0

    def rhs(self, t: float, x: np.ndarray, u: Sequence[float]) -> np.ndarray:  # noqa: ARG002
        return unicycle_rhs(x, u[0], u[1])

    def initial_state(self, start) -> np.ndarray:
        return np.array([start[0], start[1], start[2]], dtype=float)

    @staticmethod
    def euler_step(t: float, state: np.ndarray, u: Sequence[float], dt: float) -> np.ndarray:  # noqa: ARG004
        """One forward-Euler step of Eq. (1), written out (the generic `euler` on
        `rhs` gives the same step up to rounding; this form keeps the paper tables'
        committed numbers to the last bit and is faster)."""
        v, omega = u[0], u[1]
        psi = state[2]
        return np.array([state[0] + dt * v * math.cos(psi), state[1] + dt * v * math.sin(psi),
                         psi + dt * omega])


class IdentityLoop:
    """The inner loop of a plant whose inputs are the command (v, omega) itself."""

    def reset(self) -> None:
        pass

    def inputs(self, t: float, x: np.ndarray, command):  # noqa: ARG002
        return command


def euler(plant, t: float, x: np.ndarray, u, dt: float) -> np.ndarray:
    """One forward-Euler step of ``plant.rhs`` with ``u`` held over ``dt`` (s)."""
    return x + dt * plant.rhs(t, x, u)


def rk4(plant, t: float, x: np.ndarray, u, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step of ``plant.rhs`` with ``u`` held over ``dt`` (s)."""
    f = plant.rhs
    k1 = f(t, x, u)
    k2 = f(t + 0.5 * dt, x + 0.5 * dt * k1, u)
    k3 = f(t + 0.5 * dt, x + 0.5 * dt * k2, u)
    k4 = f(t + dt, x + dt * k3, u)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def stepper(plant, name: str) -> Callable[[float, np.ndarray, object, float], np.ndarray]:
    """``step(t, x, u, dt)`` for ``plant`` by the integrator ``name`` (``"euler"``, ``"rk4"``);
    a plant's own written-out ``euler_step(t, x, u, dt)`` is used when it has one."""
    if name == "euler":
        own = getattr(plant, "euler_step", None)
        if own is not None:
            return own
        return lambda t, x, u, dt: euler(plant, t, x, u, dt)
    if name == "rk4":
        return lambda t, x, u, dt: rk4(plant, t, x, u, dt)
    raise KeyError(name)


PLANTS = registry("plants")
"""``plant.name`` -> plant class (a `blfmpc.registry.Registry`; ``PLANTS.entry(name)``
gives the registration with its parameters and config section)."""
INNER_LOOPS: dict[str, Callable[..., object]] = {"identity": IdentityLoop}


def register_plant(name: str, *, params: type | None = None, section: str | None = None,
                   parse: Callable | None = None, display_name: str | None = None):
    """Class decorator: make a plant available as ``plant.name=<name>`` in config.

    The one config convention: a plant with parameters names its top-level config ``section``
    (default: ``name``) and its parameter dataclass ``params`` (frozen, each field named in its
    docstring, defaults for a plugin's); ``parse`` replaces the generic parser for a nested
    section (the marine plant's ``marine_params``). The validated parameters reach
    ``from_config(params)`` and, when the plant has one, ``inner_loop(params)``; a plant without
    parameters is built as ``cls()`` (or ``cls.from_config(None)``) with the identity inner loop."""
    if (params is not None or parse is not None) and section is None:
        section = name

    def deco(cls):
        PLANTS.add(Entry(name, cls, params_cls=params, section=section, parse=parse,
                         display_name=display_name or name, notes=(cls.__doc__ or "").strip().split("\n")[0]))
        return cls
    return deco


register_plant("unicycle", display_name="unicycle (Eq. 1)")(Unicycle)
