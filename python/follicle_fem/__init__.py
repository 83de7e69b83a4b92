"""follicle_fem: the whisker-follicle model of Luo et al. (2021) and the fem-model layer.

A native package (Rust, PyO3) wrapping the same code as the ``follicle`` command:

>>> import follicle_fem as ff
>>> m = ff.load("models/luo2021.ron")
>>> s = m.solve(k3=1e6)             # N/m
>>> s.r_rs, s.shape                 # m, "C" | "S1" | "S2"

SI units throughout: m, rad, N, N·m, Pa, s, Hz. Parameters are given in the unit their model
file states (``Model.parameters`` lists it). Errors are :class:`ModelError` (a ``ValueError``)
with the command line's located messages.
"""

from ._native import (
    Modal,
    Model,
    ModelError,
    Parameter,
    Solution,
    Transient,
    load,
    loads,
    study,
)

__all__ = [
    "Modal",
    "Model",
    "ModelError",
    "Parameter",
    "Solution",
    "Transient",
    "load",
    "loads",
    "study",
]
__version__ = "0.1.0"
