"""geograsp: analysis and geometric-approach control of internal forces in power grasps.

Pipeline: scene → model → linearize → analysis → synthesis → simulate → record.
"""

from geograsp.errors import (
    GeograspError,
    GeograspWarning,
    InputError,
    NumericalError,
    RobotError,
    SceneError,
    SolverError,
)
from geograsp.threads import blas_threads

__version__ = "0.1.0"

__all__ = [
    "GeograspError",
    "GeograspWarning",
    "InputError",
    "NumericalError",
    "RobotError",
    "SceneError",
    "SolverError",
    "__version__",
    "blas_threads",
]
