"""tremor-mpc from Python: scenarios, wrist models, the MPC and QP solvers (numpy in and out).

The implementation is the Rust toolkit (module ``tremor_mpc._native``); see ``__init__.pyi``
for the signatures.
"""

from ._native import Model, Mpc, __version__, run, solve_qp

__all__ = ["Model", "Mpc", "run", "solve_qp", "__version__"]
