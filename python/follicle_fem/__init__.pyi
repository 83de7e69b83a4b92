"""Type stubs of follicle_fem (the native module follicle_fem._native). SI units throughout."""

from os import PathLike
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = Union[float, Sequence[float], npt.NDArray[np.float64]]
Table = Any  # pandas.DataFrame when pandas is installed (or as_frame=True), else dict[str, np.ndarray]

class ModelError(ValueError):
    """A model, study or option error with the CLI's located message (file, line:column, item)."""

class Parameter:
    """One model parameter, its value after the model's overrides."""

    name: str
    """Name used in expressions and overrides."""
    value: float
    """Value, in `unit`."""
    unit: str
    """Unit as written in the file ("N/m", "Pa", "deg", "-")."""
    source: str
    """Where the value comes from (paper, assumption)."""
    expression: str
    """The expression as written in the file."""

def load(path: Union[str, PathLike[str]], case: Optional[str] = None) -> Model:
    """Load a model file (RON) with the follicle sections; `case` applies a load case.

    Raises ModelError with the `follicle` command's message.
    """

def loads(text: str, path: str = "<string>", case: Optional[str] = None) -> Model:
    """Build a model from RON text; `path` labels errors and anchors relative `extends`/`Include`."""

def study(
    path: Union[str, PathLike[str]],
    threads: Optional[int] = None,
    out: Optional[Union[str, PathLike[str]]] = None,
    as_frame: Optional[bool] = None,
) -> Table:
    """Run a RON study file as `follicle study` and return its results table.

    Columns are those of the CLI's results.csv, units in the names (e.g. `k3_N_per_m`,
    `r_rs_m`): float64 arrays, `sign_changes` int64, `shape` strings, `feasible` booleans.
    With `out`, results.csv and the study's figures are written there too.
    """

class Model:
    """A validated model with the overrides it carries. Pickles by source text and overrides."""

    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def path(self) -> str:
        """The file read (as given) or the `path` label of `loads`."""
    @property
    def case(self) -> Optional[str]:
        """The load case applied, if any."""
    @property
    def overrides(self) -> dict[str, float]:
        """Overrides this model carries (see `with_overrides`), in each parameter's unit."""
    @property
    def parameters(self) -> list[Parameter]:
        """All parameters in file order, values after the model's overrides."""
    def parameter(self, name: str) -> Parameter:
        """One parameter; ModelError listing the known names if there is none called `name`."""
    def with_overrides(self, **overrides: float) -> Model:
        """A copy with parameter overrides applied before every later call's (and pickled)."""
    @property
    def dof_labels(self) -> list[str]:
        """DOF labels "NODE KIND" (e.g. "W1 Uy") in equation order."""
    @property
    def node_names(self) -> list[str]: ...
    @property
    def element_names(self) -> list[str]: ...
    @property
    def has_follicle(self) -> bool:
        """Whether r(x), r_rs and the shape class are defined (a `follicle` section)."""
    def solve(self, bc: str = "penalty", **overrides: float) -> Solution:
        """Static solve, as `follicle solve --bc BC --set NAME=VALUE ...`.

        bc: "penalty" (the model's β) or "elimination" (exact). Overrides in each parameter's
        unit, e.g. k3=1e6 (N/m).
        """
    def sweep(
        self,
        grid: bool = False,
        outputs: Sequence[str] = (),
        threads: Optional[int] = None,
        as_frame: Optional[bool] = None,
        **values: ArrayLike,
    ) -> Table:
        """Solve at many points in parallel (GIL released) with the study engine (penalty).

        values: each swept parameter's values in its unit, zipped (equal lengths; a number
        is broadcast) or, with grid=True, the Cartesian product (first argument slowest).
        outputs: extra columns, "NODE KIND" (m or rad), "reaction NODE KIND" (N or N·m),
        "force SPRING" (N, tension positive), "end ELEMENT From|To Axial|Shear|Moment"
        (N or N·m) or a parameter name.
        Returns the swept values, r_rs (m), shape ("C"/"S1"/"S2") and sign_changes for
        follicle models, and the outputs, as a DataFrame (pandas present) or dict of arrays.
        """
    def modal(self, modes: int = 6, **overrides: float) -> Modal:
        """The lowest `modes` natural frequencies and shapes, as `follicle modal --modes N`."""
    def transient(self, t_end: float, dt: float, hht: Optional[float] = None, **overrides: float) -> Transient:
        """Integrate from rest to t_end (s) with step dt (s); hht: HHT-α, α in [0, 1/3]."""

class Solution:
    """A solve: the quantities of `follicle solve --json`, SI units."""

    @property
    def dofs(self) -> npt.NDArray[np.float64]:
        """DOF values in equation order (`dof_labels`), m and rad."""
    @property
    def dof_labels(self) -> list[str]:
        """"NODE KIND" of each entry of `dofs`."""
    @property
    def dof_units(self) -> list[str]:
        """"m" or "rad" for each entry of `dofs`."""
    def dof(self, label: str) -> float:
        """One DOF value by label ("W4 Uy"), m or rad."""
    @property
    def bc(self) -> str: ...
    @property
    def penalty_beta(self) -> Optional[float]:
        """β used (N/m), None with elimination."""
    @property
    def parameters(self) -> dict[str, float]:
        """Parameter values of this solve, each in its unit."""
    @property
    def reactions(self) -> list[dict[str, Any]]:
        """{dof, prescribed (m/rad), value (N or N·m, applied by the constraint), unit}."""
    @property
    def spring_forces(self) -> list[dict[str, Any]]:
        """{name, stiffness (N/m), elongation (m), force (N, tension positive)}."""
    @property
    def end_forces(self) -> list[dict[str, Any]]:
        """{name, axial (N), shear (N), moment (N·m)}, each a (from, to) pair, local frame."""
    @property
    def r_rs(self) -> Optional[float]:
        """r = u − f at the ring sinus, m (positive: opposite to the deflection)."""
    @property
    def x_rs(self) -> Optional[float]:
        """Ring-sinus depth from the follicle base, m."""
    @property
    def shape(self) -> Optional[str]:
        """Shape class of r(x): "C", "S1" or "S2"."""
    @property
    def sign_changes(self) -> Optional[int]: ...
    @property
    def landmarks(self) -> Optional[dict[str, float]]:
        """Landmark depths, m."""
    @property
    def profile(self) -> Optional[dict[str, npt.NDArray[np.float64]]]:
        """Arrays x (depth), u (whisker), f (wall), r = u − f, all m."""
    @property
    def transverse(self) -> Optional[dict[str, Any]]:
        """Space models: direction (rad), r_rs_across (m), r_rs_magnitude (m), r_rs_angle
        (rad), r_across (array, m, at profile["x"]); None in Line and Plane models."""
    def to_json(self) -> str:
        """The JSON of `follicle solve --json` for this solve."""

class Modal:
    """Natural frequencies and mode shapes."""

    @property
    def frequencies(self) -> npt.NDArray[np.float64]:
        """Hz, ascending."""
    @property
    def omega(self) -> npt.NDArray[np.float64]:
        """rad/s."""
    @property
    def shapes(self) -> npt.NDArray[np.float64]:
        """(modes, DOFs), M-orthonormal (m/√kg), constrained DOFs 0."""
    @property
    def dof_labels(self) -> list[str]: ...
    @property
    def massless(self) -> list[str]: ...

class Transient:
    """A transient run: every step's state."""

    @property
    def t(self) -> npt.NDArray[np.float64]:
        """Times, s."""
    @property
    def u(self) -> npt.NDArray[np.float64]:
        """(times, DOFs), m and rad."""
    @property
    def dof_labels(self) -> list[str]: ...
    @property
    def r_rs(self) -> Optional[npt.NDArray[np.float64]]:
        """r(RS, t), m."""
    @property
    def x_rs(self) -> Optional[float]:
        """m."""
    @property
    def depths(self) -> npt.NDArray[np.float64]:
        """Default depths of r(), m from the follicle base."""
    def r(self, x: Optional[ArrayLike] = None) -> npt.NDArray[np.float64]:
        """r(x, t) = u − f, m, shape (times, depths), at depths x (m; default `depths`)."""
