"""The steering fuzzy systems shipped with pipetrack, and their validation.

pipetrack ships three MATLAB-format systems in ``pipetrack/data``, each
loadable by name (:data:`SHIPPED_SYSTEMS`):

``paper.fis`` (``"paper"``)
    The hand-written 13-rule Mamdani system (the paper gives only its
    shape; ``docs/steering.md`` explains each rule's heuristic).
``paper_tuned.fis`` (``"paper_tuned"``, the default: :data:`DEFAULT_FIS`)
    The same rule base with membership parameters tuned by
    ``pipetrack tune`` (see ``docs/tuning.md``): worst drift 1.43 cm on the
    paper scenario, against 11.5 cm for ``paper.fis``. The controller, the
    simulator and ``pipetrack simulate`` / ``analyze`` use it unless told
    otherwise; ``fis="paper"`` reproduces the paper's Table 1.
``direct.fis`` (``"direct"``)
    A baseline to compare against, without fuzzy reasoning: the set point
    the position features name, ``s = 90 (x5 + x6)``, as a one-rule
    Takagi-Sugeno system (``docs/steering.md``).

Any other ``.fis``, ``.fcl`` or ``.fll`` system can steer the vehicle as
long as it has the same interface: six inputs in the order x1..x6 (areas of
sub-segments 1-4, far and near position) and one output, the set point,
on a range that overlaps [0, 180]. The set point is the output clipped into
[0, 180] (:data:`SET_POINT_RANGE`), so an output universe wider than that
lets a centroid reach the ends, which it cannot inside the universe while
another term fires (docs/tuning.md, "The fuzzy system's map").
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pipetrack.errors import ConfigError
from pipetrack.fuzzy import FuzzySystem, load
from pipetrack.fuzzy.policies import RangePolicy

__all__ = [
    "DATA_DIR",
    "DEFAULT_FIS",
    "DIRECT_FIS",
    "N_FEATURES",
    "PAPER_FIS",
    "PAPER_TUNED_FIS",
    "SET_POINT_RANGE",
    "SHIPPED_SYSTEMS",
    "STEERING_RANGE_POLICY",
    "SteeringFisError",
    "clip_features",
    "load_steering_fis",
    "set_points_from_features",
]

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
PAPER_FIS = DATA_DIR / "paper.fis"
PAPER_TUNED_FIS = DATA_DIR / "paper_tuned.fis"
DIRECT_FIS = DATA_DIR / "direct.fis"
#: The system used when none is given (``fis=None``): the tuned one. Tuning itself
#: starts from ``paper.fis`` (:data:`pipetrack.tuning.session.DEFAULT_BASE`).
DEFAULT_FIS = PAPER_TUNED_FIS
#: The shipped systems by name, as :func:`load_steering_fis` (and so the
#: controller, the simulator and the commands' ``--fis``) accepts them.
SHIPPED_SYSTEMS: dict[str, Path] = {
    "paper": PAPER_FIS,
    "paper_tuned": PAPER_TUNED_FIS,
    "direct": DIRECT_FIS,
}

N_FEATURES = 6
#: The steering controller's input policy: features are clipped into each
#: input's range before fuzzification (the paper's clip into [0.1, 1]),
#: whatever the file's dialect says (MATLAB and FuzzyLite do not clip).
STEERING_RANGE_POLICY: RangePolicy = "clip"


def clip_features(system: FuzzySystem, features: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Features clipped into the system's input ranges: the controller's input policy.

    The paper clips the six features into its universe [0.1, 1]; the
    controller states that policy here (:data:`STEERING_RANGE_POLICY`) instead
    of relying on the system's ``range_policy``, which follows the file's
    dialect (MATLAB and FuzzyLite evaluate raw values). With a system whose
    policy is ``"clip"`` the result is bit-identical to the engine's own clip.

    Parameters
    ----------
    system
        A steering system.
    features
        Shape (n, 6) or (6,).

    Returns
    -------
    numpy.ndarray
        The features, float64, each column clipped into its input's range.
    """
    x = np.asarray(features, dtype=np.float64)
    lo = np.array([v.range[0] for v in system.inputs])
    hi = np.array([v.range[1] for v in system.inputs])
    if x.shape[-1:] != lo.shape:
        return x  # the engine names the shape error
    clipped: npt.NDArray[np.float64] = np.minimum(np.maximum(x, lo), hi)
    return clipped


#: The set point's range (90 = straight): a system's output is clipped into it.
SET_POINT_RANGE = (0.0, 180.0)


class SteeringFisError(ConfigError):
    """A fuzzy system does not have the steering interface (6 inputs, 1 output)."""


def load_steering_fis(fis: FuzzySystem | str | Path | None = None) -> FuzzySystem:
    """Load and check a steering fuzzy system.

    Parameters
    ----------
    fis
        A system, a path to a ``.fis``/``.fcl``/``.fll`` file, or ``None`` for
        :data:`DEFAULT_FIS`, the shipped tuned ``paper_tuned.fis``. The names
        ``"paper"`` (the untuned system of the paper's Table 1),
        ``"paper_tuned"`` and ``"direct"`` select the shipped files
        (:data:`SHIPPED_SYSTEMS`).

    Returns
    -------
    FuzzySystem
        The system, checked to have 6 inputs and 1 output whose range
        overlaps [0, 180]. Its inputs are clipped into their ranges when it
        steers (:func:`clip_features`), whatever its file's dialect says; a
        system read from a file whose dialect does not clip (MATLAB's) gets
        ``range_policy=STEERING_RANGE_POLICY`` too. A system passed in is
        returned as it is.

    Raises
    ------
    SteeringFisError
        If the system does not have the steering interface.
    FisFormatError
        If the file is malformed.
    """
    if fis is None:
        fis = DEFAULT_FIS
    if isinstance(fis, str) and fis in SHIPPED_SYSTEMS:
        fis = SHIPPED_SYSTEMS[fis]
    if isinstance(fis, FuzzySystem):
        system = fis
    else:
        system = load(Path(fis))
        if system.range_policy == "none":
            # a file read in its dialect (MATLAB: raw inputs) gets the
            # controller's own policy, so that evaluating the system directly
            # decides as the controller does (clip_features does the same)
            system = replace(system, range_policy=STEERING_RANGE_POLICY)
    where = f"fuzzy system {system.name!r}"
    if len(system.inputs) != N_FEATURES:
        raise SteeringFisError(
            f"{where}: has {len(system.inputs)} inputs, expected {N_FEATURES} "
            "(x1..x4 sub-segment areas, x5 far position, x6 near position)"
        )
    if len(system.outputs) != 1:
        raise SteeringFisError(
            f"{where}: has {len(system.outputs)} outputs, expected 1 (the set point)"
        )
    lo, hi = system.outputs[0].range
    if not (lo < SET_POINT_RANGE[1] and hi > SET_POINT_RANGE[0]):
        raise SteeringFisError(
            f"{where}: output {system.outputs[0].name!r} has range [{lo:g}, {hi:g}], "
            "expected a range that overlaps [0, 180] (90 = straight; the set point is the "
            "output clipped into [0, 180])"
        )
    return system


def set_points_from_features(
    system: FuzzySystem, features: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """Set points for rows of features: the pure core of the controller.

    Parameters
    ----------
    system
        A steering system (see :func:`load_steering_fis`).
    features
        Shape (n, 6) or (6,): x1..x6 per row.

    Returns
    -------
    numpy.ndarray
        Shape (n,): the set point for each row, the output clipped into
        [0, 180] (:data:`SET_POINT_RANGE`). A row for which no rule fires
        gets the system's no-rule default.
    """
    out = system.evaluate(clip_features(system, features))
    result: npt.NDArray[np.float64] = np.clip(out[:, 0], *SET_POINT_RANGE)
    return result
