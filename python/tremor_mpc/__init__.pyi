"""Type stubs of tremor_mpc (the Rust extension tremor_mpc._native).

Units: rad, rad/s, N m, s. State x = [RUD, FE, dRUD, dFE]; device torques u and human torques
h are 2-vectors (RUD, FE for the forearm model; the motor torques u21, u22 for TAWE).
"""

from os import PathLike
from typing import Any, Literal, Mapping, Optional, Sequence, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]
ControllerName = Literal["passive", "pd", "mpc", "mpc_active", "mpc_bmflc_paper"]
SolverName = Literal["active-set", "riccati", "riccati-ipm", "clarabel"]

class Trace(TypedDict):
    """One controller's signals, one array per signal (T control steps)."""

    t: FloatArray  # (T,) s
    x: FloatArray  # (T, 4) rad, rad/s
    x_ref: FloatArray  # (T, 4)
    u: FloatArray  # (T, 2) device torque, N m
    tau: FloatArray  # (T, 2) wrist torque B u, N m
    h: FloatArray  # (T, 2) human torque, N m

class RunResult(TypedDict):
    summary: dict[str, Any]  # the CLI's summary.json
    trace: dict[str, Trace]  # by controller key

def run(
    scenario: Union[str, PathLike[str]],
    controllers: Optional[Sequence[ControllerName]] = None,
    *,
    seed: Optional[int] = None,
    duration: Optional[float] = None,
    set: Sequence[str] = (),
) -> RunResult:
    """Runs a scenario (a built-in name, a TOML file or TOML text) and returns its summary
    (the dict of summary.json) and traces (numpy arrays). ``controllers`` replaces the
    scenario's list; ``set`` ("KEY=VALUE", dotted keys of the file format), ``seed`` and
    ``duration`` (s) override its keys as ``tremor-mpc run --set/--seed/--duration``.
    Raises ValueError on bad input."""

def solve_qp(
    qp: Union[Mapping[str, Any], str, PathLike[str]],
    solver: SolverName = "active-set",
    tolerance: float = 1e-8,
    polish: bool = False,
) -> dict[str, Any]:
    """Solves an ocp-qp-json/1 QP (a dict, its JSON text or a file) as ``tremor-mpc qp solve``
    does and returns the format's solution dict (status, iterations, objective, x, u, ...)."""

class Model:
    """A wrist model: ``Model("forearm" | "tawe", params="simulation" | "controller")``.

    Convention ``M qdd + bias = B u + B_h h``."""

    def __init__(
        self,
        name: Literal["forearm", "tawe"] = "forearm",
        params: Literal["simulation", "controller"] = "simulation",
    ) -> None: ...
    @property
    def name(self) -> str: ...
    def eval(
        self,
        state: ArrayLike,
        input: Optional[ArrayLike] = None,
        human: Optional[ArrayLike] = None,
    ) -> dict[str, Any]:
        """The dict of ``tremor-mpc model eval``: model, coordinates, q, qd, M (2, 2),
        bias (2,), B (2, 2), B_h (2, 2), qdd (2,), constraint_residual."""
    def linearize(
        self,
        state: ArrayLike,
        input: Optional[ArrayLike] = None,
        human: Optional[ArrayLike] = None,
    ) -> dict[str, FloatArray]:
        """Exact Jacobians of x' = f(x, u, h): f (4,), A (4, 4), B (4, 2), E (4, 2)."""
    def info(self) -> dict[str, Any]:
        """What ``tremor-mpc model info`` prints: params, origin, equilibrium (with
        eigenvalues), limits, hold_input."""

class Mpc:
    """The paper's MPC: ``Mpc(model="forearm", **settings)``; settings are the keys of a
    scenario's [mpc] section (horizon, linearize_every, discretization, solver,
    max_iterations, along_prediction, gram_in_prepare, q, p, r, x_min, x_max, u_min, u_max)
    and dt (s)."""

    def __init__(self, model: Union[Model, Literal["forearm", "tawe"]] = "forearm", **settings: Any) -> None: ...
    @property
    def horizon(self) -> int: ...
    @property
    def dt(self) -> float: ...
    def prepare(
        self,
        x_pred: ArrayLike,
        x_ref: ArrayLike,
        h_pred: Optional[ArrayLike] = None,
    ) -> None:
        """Before the measurement: x_pred (4,), x_ref (N+1, 4) or (4,), h_pred (N, 2), (2,)
        or None (zero)."""
    def feedback(self, x: ArrayLike) -> FloatArray:
        """When the measurement x (4,) arrives: the device torque (2,), inside the limits."""
    def last_step(self) -> Optional[dict[str, Any]]:
        """The last feedback step: u, status, fallback, iterations, solve_time_us."""
    def stats(self) -> dict[str, Any]:
        """steps, qp_failures, fallbacks, linearizations, solver, solve_time_us,
        prepare_time_us, feedback_time_us (median, p99, max), qp_iterations,
        solve_times_us (array)."""
