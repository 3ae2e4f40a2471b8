"""A Kalman filter on the pipe's axis in the image, for video (issue 19).

The measurement ``z`` is the pipe's axis as the centre columns at two
reference rows of the picture, ``z = (u_near, u_far)``, in picture widths
(``u = (col + 0.5) / width``, as the features ``x5``, ``x6``; 0.5 = the
centre), at the rows :data:`REFERENCE_ROWS_FRAC` of the picture's height
(0.75 and 0.25: the middles of its lower and upper halves, where the fitted
line is best determined). A left-right mirror maps ``u`` to ``1 - u``, so the
filter commutes with the mirror; two columns rather than (offset, angle) keep
the measurement linear and both components in one unit.

Two motion models (one frame per step, ``dt = 1``):

``"constant-velocity"`` (default)
    ``x = (u_near, u_far, u_near', u_far')``, ``F = [[I, I], [0, I]]``,
    ``Q`` the piecewise-constant white acceleration of std ``q`` per frame
    (Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to Tracking
    and Navigation*, 2001, sec. 6.3.3: ``Q = q**2 G G^T``, ``G = (1/2, 1)``
    per coordinate). The pipe moves smoothly in the picture (on the
    simulator's development videos its axis moves 0.0135 picture widths per
    frame, its per-frame change of speed is 4 to 8 times smaller), so a
    velocity predicts it better than the last position, through gaps most
    of all.
``"random-walk"``
    ``x = (u_near, u_far)``, ``F = I``, ``Q = q**2 I``: the axis stays where
    it was, up to a random step of ``q`` per frame. More forgiving of a
    measurement noise set too low, it lags a moving pipe.

``H = [I 0]`` and ``R = r**2 I`` in both. The pure functions
:func:`predict`, :func:`update`, :func:`nis`, :func:`gate` and
:func:`chi2_quantile` work on arrays (a leading batch axis broadcasts) and
use the textbook's symbols (``x``, ``P``, ``F``, ``Q``, ``H``, ``R``, ``z``,
innovation ``y``, its covariance ``S``, gain ``K``); :class:`AxisFilter` is
the thin stateful wrapper (:class:`~pipetrack.vision.Tracker` holds one).

The gate refuses a measurement whose normalised innovation squared
``y^T S^-1 y`` exceeds the chi-square quantile of ``gate_probability`` with
``dim z`` degrees of freedom (Bar-Shalom et al. 2001, sec. 5.4.2 and
table 1.5.4-1: 9.21 for 2 degrees of freedom at 99 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack._frozen import stored
from pipetrack.errors import ConfigError

__all__ = [
    "AXIS_MODELS",
    "REFERENCE_ROWS_FRAC",
    "AxisFilter",
    "AxisFilterOptions",
    "AxisModel",
    "AxisStep",
    "chi2_quantile",
    "gate",
    "model_matrices",
    "nis",
    "predict",
    "update",
]

FloatArray = npt.NDArray[np.float64]
AxisModel = Literal["random-walk", "constant-velocity"]
#: The motion models of :class:`AxisFilterOptions`.
AXIS_MODELS: tuple[str, ...] = ("constant-velocity", "random-walk")
#: Rows of the measurement, as fractions of the picture's height from the top:
#: ``z = (u at 0.75, u at 0.25)`` (near first).
REFERENCE_ROWS_FRAC = (0.75, 0.25)
_DIM_Z = 2


# --------------------------------------------------------------------------
# The pure core
# --------------------------------------------------------------------------


def predict(
    x: npt.ArrayLike, P: npt.ArrayLike, F: npt.ArrayLike, Q: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """The Kalman prediction ``x = F x``, ``P = F P F^T + Q``.

    Parameters
    ----------
    x
        State, shape ``(..., n)``.
    P
        State covariance, ``(..., n, n)``.
    F
        State transition, ``(n, n)`` (or broadcasting with ``P``).
    Q
        Process noise covariance, ``(n, n)``.

    Returns
    -------
    tuple of numpy.ndarray
        The predicted ``(x, P)``; ``P`` is symmetrised.
    """
    x_ = np.asarray(x, dtype=np.float64)
    P_ = np.asarray(P, dtype=np.float64)
    F_ = np.asarray(F, dtype=np.float64)
    x_out: FloatArray = np.einsum("...ij,...j->...i", F_, x_)
    P_out = F_ @ P_ @ F_.swapaxes(-1, -2) + np.asarray(Q, dtype=np.float64)
    return x_out, _symmetric(P_out)


def update(
    x: npt.ArrayLike,
    P: npt.ArrayLike,
    z: npt.ArrayLike,
    H: npt.ArrayLike,
    R: npt.ArrayLike,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The Kalman update with measurement ``z``, Joseph form.

    ``y = z - H x``, ``S = H P H^T + R``, ``K = P H^T S^-1``, ``x = x + K y``,
    ``P = (I - K H) P (I - K H)^T + K R K^T`` (the Joseph form keeps ``P``
    symmetric positive definite under rounding; Bar-Shalom et al. 2001,
    eq. 5.2.3-18).

    Parameters
    ----------
    x, P
        Prior state ``(..., n)`` and covariance ``(..., n, n)``.
    z
        Measurement, ``(..., m)``.
    H
        Measurement matrix, ``(m, n)``.
    R
        Measurement noise covariance, ``(m, m)``.

    Returns
    -------
    tuple of numpy.ndarray
        ``(x, P, y, S)``: the posterior state and covariance, the innovation
        and its covariance (for :func:`nis`).
    """
    x_ = np.asarray(x, dtype=np.float64)
    P_ = np.asarray(P, dtype=np.float64)
    H_ = np.asarray(H, dtype=np.float64)
    R_ = np.asarray(R, dtype=np.float64)
    Ht = H_.swapaxes(-1, -2)
    y: FloatArray = np.asarray(z, dtype=np.float64) - np.einsum("...ij,...j->...i", H_, x_)
    HP = H_ @ P_  # (once: both products below start with it)
    S = _symmetric(HP @ Ht + R_)
    # K^T = S^-1 H P (P and S symmetric)
    K = np.linalg.solve(S, HP).swapaxes(-1, -2)
    x_out: FloatArray = x_ + np.einsum("...ij,...j->...i", K, y)
    A = _eye(P_.shape[-1]) - K @ H_
    P_out = A @ P_ @ A.swapaxes(-1, -2) + K @ R_ @ K.swapaxes(-1, -2)
    return x_out, _symmetric(P_out), y, S


def nis(y: npt.ArrayLike, S: npt.ArrayLike) -> FloatArray:
    """The normalised innovation squared ``y^T S^-1 y``.

    Parameters
    ----------
    y
        Innovation, ``(..., m)``.
    S
        Its covariance, ``(..., m, m)``, positive definite.

    Returns
    -------
    numpy.ndarray
        Shape ``(...)`` (a 0-d array for one innovation).
    """
    y_ = np.asarray(y, dtype=np.float64)
    w = np.linalg.solve(np.asarray(S, dtype=np.float64), y_[..., None])[..., 0]
    out: FloatArray = np.einsum("...i,...i->...", y_, w)
    return out


def gate(y: npt.ArrayLike, S: npt.ArrayLike, *, threshold: float) -> npt.NDArray[np.bool_]:
    """Whether innovations fall inside the gate: ``nis(y, S) <= threshold``.

    Parameters
    ----------
    y, S
        As for :func:`nis`.
    threshold
        The gate, e.g. ``chi2_quantile(0.99, dof=2)`` (9.21).

    Returns
    -------
    numpy.ndarray
        bool, shape ``(...)``.
    """
    out: npt.NDArray[np.bool_] = np.asarray(nis(y, S) <= threshold)
    return out


def _lower_gamma_regularised(a: float, x: float) -> float:
    """``P(a, x)``, the regularised lower incomplete gamma function.

    Series for ``x < a + 1``, Lentz's continued fraction otherwise
    (Press et al., *Numerical Recipes*, 3rd ed., sec. 6.2).
    """
    if x <= 0.0:
        return 0.0
    log_front = a * math.log(x) - x - math.lgamma(a)
    if x < a + 1.0:
        term = total = 1.0 / a
        ap = a
        for _ in range(1000):
            ap += 1.0
            term *= x / ap
            total += term
            if abs(term) < abs(total) * 1e-16:
                break
        return min(total * math.exp(log_front), 1.0)
    tiny = 1e-300
    b = x + 1.0 - a
    c = 1.0 / tiny
    d = 1.0 / b
    h = d
    for i in range(1, 1000):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-16:
            break
    return max(1.0 - math.exp(log_front) * h, 0.0)


def chi2_quantile(probability: float, *, dof: int) -> float:
    """The chi-square quantile: ``t`` with ``Pr(chi2_dof <= t) = probability``.

    Parameters
    ----------
    probability
        In (0, 1).
    dof
        Degrees of freedom, an integer >= 1.

    Returns
    -------
    float
        The quantile (bisection on the CDF to 1e-12 relative; 2 degrees of
        freedom have the closed form ``-2 ln(1 - probability)``).

    Raises
    ------
    ConfigError
        If ``probability`` is not in (0, 1) or ``dof`` not an integer >= 1.
    """
    p = _checks.number("probability", probability, low=0, high=1, low_open=True, high_open=True)
    dof = _checks.integer("dof", dof, low=1)
    if dof == 2:
        return -2.0 * math.log1p(-p)
    a = 0.5 * float(dof)
    low, high = 0.0, max(2.0 * float(dof), 1.0)
    while _lower_gamma_regularised(a, 0.5 * high) < p:
        high *= 2.0
    for _ in range(200):
        mid = 0.5 * (low + high)
        if _lower_gamma_regularised(a, 0.5 * mid) < p:
            low = mid
        else:
            high = mid
        if high - low <= 1e-12 * high:
            break
    return 0.5 * (low + high)


def model_matrices(
    model: AxisModel, *, process_sigma_frac: float, measurement_sigma_frac: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(F, Q, H, R)`` of a motion model (one frame per step).

    Parameters
    ----------
    model
        ``"random-walk"`` or ``"constant-velocity"`` (see the module).
    process_sigma_frac
        ``q``: std of the random step per frame (random walk) or of the white
        acceleration per frame (constant velocity), in picture widths.
    measurement_sigma_frac
        ``r``: std of a measured column, in picture widths.

    Returns
    -------
    tuple of numpy.ndarray
        ``F`` and ``Q`` (n, n), ``H`` (2, n), ``R`` (2, 2); n = 2 or 4.
    """
    eye = np.eye(_DIM_Z)
    q2, r2 = process_sigma_frac**2, measurement_sigma_frac**2
    if model == "random-walk":
        return eye.copy(), q2 * eye, eye.copy(), r2 * eye
    if model == "constant-velocity":
        F = np.block([[eye, eye], [np.zeros((2, 2)), eye]])
        g = np.array([0.5, 1.0])
        Q = q2 * np.kron(np.outer(g, g), eye)
        H = np.hstack([eye, np.zeros((2, 2))])
        return F, Q, H, r2 * eye
    raise ConfigError(f"model: expected one of {AXIS_MODELS}, got {model!r}")


def _symmetric(P: FloatArray) -> FloatArray:
    out: FloatArray = 0.5 * (P + P.swapaxes(-1, -2))
    return out


@lru_cache(maxsize=8)
def _eye(n: int) -> FloatArray:
    """``np.eye(n)``, made once (read-only)."""
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


# --------------------------------------------------------------------------
# The class's scalar step: the same floats as the core, without NumPy's
# per-call cost on 2 x 2 and 4 x 4 arrays
# --------------------------------------------------------------------------
#
# Every product with an entry of F or H is by 0 or 1, hence exact, and no
# row of F or H has more than two ones: each entry of F x, F P F^T, H P and
# H P H^T is one rounded sum, the same in any order (BLAS's and einsum's
# accumulators start at +0.0, so ``0.0 + a`` keeps their sign of zero).
# The 2 x 2 solves are LAPACK's LU with partial pivoting in its order of
# operations (a reciprocal of the pivot, no fused multiply-add; with one
# right-hand side OpenBLAS divides, with several it multiplies by the
# reciprocals); they gave OpenBLAS's bits on 400 000 random systems and on
# every frame of the identity check of issue 24. The products with the
# gain K (the Joseph form) stay NumPy's: BLAS fuses their multiply-adds.


class _ScalarPlan:
    """The structure of ``(F, Q, H, R)`` the scalar step relies on, as index tables.

    Matrices are flat lists in row order with a 0.0 appended, at index
    ``pad``: a missing one of F or H reads it (``(0.0 + a) + 0.0`` is
    ``0.0 + a``), so every entry below is the same two-term expression.
    """

    def __init__(
        self,
        F: FloatArray,
        Q: FloatArray,
        H: FloatArray,
        R: FloatArray,
        f_rows: list[tuple[int, ...]],
        h_cols: list[int],
    ) -> None:
        self.matrices = (F, Q, H, R)  # (alive while the plan is: the key is their ids)
        self.key = (id(F), id(Q), id(H), id(R))
        n = self.n = F.shape[0]
        pad = self.pad = n * n
        cols = [(*ks, n, n)[:2] for ks in f_rows]  # F's ones, n: none
        self.fx = cols
        # F P: row i adds the rows of P F's ones pick
        self.fp = [
            (pad if a == n else a * n + k, pad if b == n else b * n + k)
            for a, b in cols
            for k in range(n)
        ]
        # (F P) F^T + Q: column j adds the columns of F P that F's row j picks
        q = Q.ravel().tolist()
        self.fpf = [
            (pad if a == n else i * n + a, pad if b == n else i * n + b, q[i * n + j])
            for i in range(n)
            for j, (a, b) in enumerate(cols)
        ]
        self.sym = [(i * n + j, j * n + i) for i in range(n) for j in range(n)]
        self.h = h_cols  # the column of H's one, row by row
        self.r: list[list[float]] = R.tolist()
        # I - K H: the entry of K (rows of two, then an appended 0.0) each entry subtracts
        self.a = [
            (float(i == j), 2 * i + h_cols.index(j) if j in h_cols else 2 * n)
            for i in range(n)
            for j in range(n)
        ]
        self.R = R


def _scalar_plan(F: FloatArray, Q: FloatArray, H: FloatArray, R: FloatArray) -> _ScalarPlan | None:
    """The plan of the scalar step, or ``None`` when the matrices do not fit it.

    It fits when ``F`` and ``H`` hold only zeros and ones, with at most two
    ones in a row of ``F``, exactly one in a row of ``H`` and at most one in
    a column of ``H``, and ``dim z = 2`` (both motion models).
    """
    n = F.shape[0]
    shapes_ok = F.shape == (n, n) and Q.shape == (n, n) and H.shape == (_DIM_Z, n)
    if not (shapes_ok and R.shape == (_DIM_Z, _DIM_Z)):
        return None
    if not (np.isin(F, (0.0, 1.0)).all() and np.isin(H, (0.0, 1.0)).all()):
        return None
    f_rows = [tuple(np.flatnonzero(row).tolist()) for row in F]
    h_rows = [np.flatnonzero(row).tolist() for row in H]
    if any(len(r) > 2 for r in f_rows) or any(len(r) != 1 for r in h_rows):
        return None
    h_cols = [r[0] for r in h_rows]
    if len(set(h_cols)) != len(h_cols):
        return None
    return _ScalarPlan(F, Q, H, R, f_rows, h_cols)


def _predict_scalar(
    x: list[float], P: list[float], plan: _ScalarPlan
) -> tuple[list[float], list[float]]:
    """:func:`predict` on flat lists (``P`` in row order), the same floats."""
    x = [*x, 0.0]
    x_out = [(0.0 + x[a]) + x[b] for a, b in plan.fx]
    P = [*P, 0.0]
    FP = [(0.0 + P[a]) + P[b] for a, b in plan.fp]
    FP.append(0.0)
    M = [((0.0 + FP[a]) + FP[b]) + q for a, b, q in plan.fpf]
    return x_out, [0.5 * (M[a] + M[b]) for a, b in plan.sym]


def _solve2(
    S: list[list[float]], cols: list[tuple[float, float]], *, several: bool
) -> list[tuple[float, float]]:
    """``S^-1 b`` for each column ``b``, as LAPACK's LU with partial pivoting rounds it.

    ``several``: OpenBLAS's order for several right-hand sides (a multiply
    by the reciprocal of each pivot) rather than for one (a division).
    """
    (a00, a01), (a10, a11) = S
    if abs(a10) > abs(a00):  # the pivot: the first of the largest magnitude
        a00, a01, a10, a11 = a10, a11, a00, a01
        cols = [(b1, b0) for b0, b1 in cols]
    r0 = 1.0 / a00
    low = a10 * r0
    u11 = a11 - low * a01
    out = []
    if several:
        r1 = 1.0 / u11
        for b0, b1 in cols:
            x1 = (b1 - low * b0) * r1
            out.append(((b0 - a01 * x1) * r0, x1))
    else:
        for b0, b1 in cols:
            x1 = (b1 - low * b0) / u11
            out.append(((b0 - a01 * x1) / a00, x1))
    return out


def _innovation(
    x: list[float], P: list[float], z: tuple[float, float], plan: _ScalarPlan
) -> tuple[list[float], list[list[float]], list[list[float]]]:
    """``(y, S, H P)`` of :func:`update` on flat lists, the same floats."""
    (h0, h1), ((r00, r01), (r10, r11)), n = plan.h, plan.r, plan.n
    y = [z[0] - (0.0 + x[h0]), z[1] - (0.0 + x[h1])]
    hp0 = [0.0 + v for v in P[h0 * n : h0 * n + n]]
    hp1 = [0.0 + v for v in P[h1 * n : h1 * n + n]]
    # H P H^T + R, symmetrised
    s00, s01 = (0.0 + hp0[h0]) + r00, (0.0 + hp0[h1]) + r01
    s10, s11 = (0.0 + hp1[h0]) + r10, (0.0 + hp1[h1]) + r11
    S = [[0.5 * (s00 + s00), 0.5 * (s01 + s10)], [0.5 * (s10 + s01), 0.5 * (s11 + s11)]]
    return y, S, [hp0, hp1]


def _nis_scalar(y: list[float], S: list[list[float]]) -> float:
    """:func:`nis` of one innovation on lists, the same float."""
    ((w0, w1),) = _solve2(S, [(y[0], y[1])], several=False)
    return (0.0 + y[0] * w0) + y[1] * w1


def _joseph(
    x: list[float],
    P: FloatArray,
    y: list[float],
    S: list[list[float]],
    HP: list[list[float]],
    plan: _ScalarPlan,
) -> tuple[FloatArray, FloatArray]:
    """The posterior ``(x, P)`` of :func:`update` from the prior ``x`` (list) and ``P``."""
    K = _solve2(S, list(zip(HP[0], HP[1], strict=True)), several=True)  # rows of K
    y0, y1 = y
    x_out = np.array([xi + ((0.0 + k0 * y0) + k1 * y1) for xi, (k0, k1) in zip(x, K, strict=True)])
    k_flat = [v for row in K for v in row]
    k_flat.append(0.0)
    n = plan.n
    A = np.array([e - (0.0 + k_flat[m]) for e, m in plan.a]).reshape(n, n)  # I - K H
    Kt = np.array(k_flat[:-1]).reshape(n, _DIM_Z).T.copy()  # K^T, laid out as solve() returns it
    P_out = A @ P @ A.swapaxes(-1, -2) + Kt.swapaxes(-1, -2) @ plan.R @ Kt
    return x_out, _symmetric(P_out)


# --------------------------------------------------------------------------
# Options and the stateful wrapper
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class AxisFilterOptions:
    """Options of the axis filter (``Tracker(axis_filter=...)``), validated once.

    The defaults were chosen on development videos of the simulator (the
    scenarios ``straight``, ``bend``, ``s-curve``, ``dim``, ``turbid``,
    ``gap``; not ``holdout``) by ``benchmarks/bench_axis_filter.py``: the
    measured axis is off the truth by 0.003 to 0.008 picture widths (std);
    ``r = 0.02`` leaves room for noisier footage (with ``r = 0.01`` a
    perception three times noisier than that makes the constant-velocity
    filter refuse about 40 % of the frames), and ``q = 0.01`` refuses no frame
    of those videos. See ``docs/vision.md``, *Tracking over frames*.

    Parameters
    ----------
    model
        ``"constant-velocity"`` (default) or ``"random-walk"``.
    process_sigma_frac
        ``q``, picture widths per frame (see :func:`model_matrices`).
    measurement_sigma_frac
        ``r``, picture widths.
    gate_probability
        Probability mass of the gate, in (0, 1): a measurement whose NIS
        exceeds ``chi2_quantile(gate_probability, dof=2)`` is refused
        (0.99 -> 9.21).
    max_missed_frames
        Frames in a row without an accepted measurement that the filter
        bridges by prediction; on the next one it gives up (an integer >= 0;
        0 gives up at the first miss).
    initial_sigma_frac
        Std of the velocity at the first measurement (constant-velocity
        model), picture widths per frame; the position starts with ``r``.

    Raises
    ------
    ConfigError
        If an option is invalid.
    """

    model: AxisModel = "constant-velocity"
    process_sigma_frac: float = 0.01
    measurement_sigma_frac: float = 0.02
    gate_probability: float = 0.99
    max_missed_frames: int = 5
    initial_sigma_frac: float = 0.05

    def __post_init__(self) -> None:
        _checks.choice("model", self.model, AXIS_MODELS)
        for name in ("process_sigma_frac", "measurement_sigma_frac", "initial_sigma_frac"):
            _checks.number(name, getattr(self, name), low=0, high=1, low_open=True)
        _checks.number(
            "gate_probability", self.gate_probability, low=0, high=1, low_open=True, high_open=True
        )
        _checks.integer("max_missed_frames", self.max_missed_frames, low=0)

    @property
    def gate_threshold(self) -> float:
        """The NIS gate, ``chi2_quantile(gate_probability, dof=2)``."""
        return chi2_quantile(self.gate_probability, dof=_DIM_Z)


Mode = Literal["off", "init", "update", "predict", "refused", "gave_up"]


@dataclass(frozen=True)
class AxisStep:
    """What the axis filter did in one frame.

    Attributes
    ----------
    mode
        ``"init"`` (first measurement), ``"update"`` (measurement accepted),
        ``"predict"`` (no usable measurement: prediction only), ``"refused"``
        (measurement outside the gate: prediction only), ``"gave_up"`` (more
        than ``max_missed_frames`` in a row without an accepted measurement:
        the state is dropped), or ``"off"`` (nothing to track yet).
    axis
        ``(u_near, u_far)``: the filtered (or predicted) centre columns at
        :data:`REFERENCE_ROWS_FRAC`, picture widths; ``None`` for ``"off"``
        and ``"gave_up"``.
    covariance
        Their 2 x 2 covariance, or ``None`` with ``axis``.
    measured
        The measurement ``z`` offered, or ``None``.
    nis
        Its normalised innovation squared (``nan`` without a gated
        measurement).
    threshold
        The gate.
    missed
        Frames in a row without an accepted measurement, this one included.
    """

    mode: Mode
    axis: tuple[float, float] | None
    covariance: tuple[tuple[float, float], tuple[float, float]] | None
    measured: tuple[float, float] | None
    nis: float
    threshold: float
    missed: int

    def to_dict(self) -> dict[str, object]:
        """Plain values for JSON."""
        return {
            "mode": self.mode,
            "axis": None if self.axis is None else list(self.axis),
            "covariance": None if self.covariance is None else [list(r) for r in self.covariance],
            "measured": None if self.measured is None else list(self.measured),
            "nis": None if math.isnan(self.nis) else self.nis,
            "threshold": self.threshold,
            "missed": self.missed,
        }


class AxisFilter:
    """The stateful axis filter: :func:`predict`, :func:`gate`, :func:`update` per frame.

    Parameters
    ----------
    options
        :class:`AxisFilterOptions` (default: the defaults).

    Attributes
    ----------
    x, P
        The state and covariance after the last step (``None`` before the
        first measurement and after giving up).
    missed
        Frames in a row without an accepted measurement.
    """

    def __init__(self, options: AxisFilterOptions | None = None) -> None:
        if options is None:
            options = AxisFilterOptions()
        if not isinstance(options, AxisFilterOptions):
            raise ConfigError(f"axis_filter: expected AxisFilterOptions or None, got {options!r}")
        self.options = options
        self.F, self.Q, self.H, self.R = model_matrices(
            options.model,
            process_sigma_frac=options.process_sigma_frac,
            measurement_sigma_frac=options.measurement_sigma_frac,
        )
        for M in (self.F, self.Q, self.H, self.R):
            M.setflags(write=False)  # the scalar step's plan is read from them once
        self._plan = _scalar_plan(self.F, self.Q, self.H, self.R)
        self.threshold = options.gate_threshold
        self.x: FloatArray | None = None
        self.P: FloatArray | None = None
        self.missed = 0

    def reset(self) -> None:
        """Drop the state (the next measurement initialises)."""
        self.x, self.P, self.missed = None, None, 0

    def _initial(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        n = self.F.shape[0]
        x = np.zeros(n)
        x[:_DIM_Z] = z
        P = np.zeros((n, n))
        P[:_DIM_Z, :_DIM_Z] = self.R
        if n > _DIM_Z:
            P[_DIM_Z:, _DIM_Z:] = self.options.initial_sigma_frac**2 * np.eye(n - _DIM_Z)
        return x, P

    def step(self, z: npt.ArrayLike | None, *, usable: bool = True) -> AxisStep:
        """Advance one frame.

        Parameters
        ----------
        z
            The measured ``(u_near, u_far)``, or ``None`` when the pipe was
            not measured.
        usable
            Whether an inside-the-gate ``z`` may update the filter; ``False``
            (a low-confidence perception) still gates ``z`` but only predicts.

        Returns
        -------
        AxisStep
            What was done, with the filtered (or predicted) axis.
        """
        m_tuple = _measurement(z)
        if self.x is None or self.P is None:
            if m_tuple is None or not usable:
                return AxisStep("off", None, None, m_tuple, math.nan, self.threshold, 0)
            self.x, self.P = self._initial(np.array(m_tuple))
            self.missed = 0
            return self._record("init", m_tuple, math.nan)
        plan = self._plan
        if plan is None or plan.key != (id(self.F), id(self.Q), id(self.H), id(self.R)):
            return self._step_arrays(m_tuple, usable=usable)
        # the same floats as predict, update and nis (see _ScalarPlan), in plain Python
        n = plan.n
        xs, Ps = _predict_scalar(self.x.tolist(), self.P.ravel().tolist(), plan)
        P_prior = np.array(Ps).reshape(n, n)
        value = math.nan
        if m_tuple is not None:
            y, S, HP = _innovation(xs, Ps, m_tuple, plan)
            value = _nis_scalar(y, S)
            if value <= self.threshold and usable:
                self.x, self.P = _joseph(xs, P_prior, y, S, HP, plan)
                self.missed = 0
                return self._record("update", m_tuple, value)
        self.x, self.P = np.array(xs), P_prior
        return self._missed(m_tuple, value, xs, [Ps[:2], Ps[n : n + 2]])

    def _step_arrays(self, m_tuple: tuple[float, float] | None, *, usable: bool) -> AxisStep:
        """The step on arrays, with :func:`predict`, :func:`update` and :func:`nis`."""
        assert self.x is not None
        assert self.P is not None
        self.x, self.P = predict(self.x, self.P, self.F, self.Q)
        value = math.nan
        if m_tuple is not None:
            x_new, P_new, y, S = update(self.x, self.P, np.array(m_tuple), self.H, self.R)
            value = float(nis(y, S))
            if value <= self.threshold and usable:
                self.x, self.P, self.missed = x_new, P_new, 0
                return self._record("update", m_tuple, value)
        return self._missed(m_tuple, value)

    def _missed(
        self,
        m_tuple: tuple[float, float] | None,
        value: float,
        x: list[float] | None = None,
        P: list[list[float]] | None = None,
    ) -> AxisStep:
        """A frame without an accepted measurement: predict, or give up."""
        self.missed += 1
        if self.missed > self.options.max_missed_frames:
            missed = self.missed
            self.reset()
            return AxisStep("gave_up", None, None, m_tuple, value, self.threshold, missed)
        mode: Mode = "refused" if value > self.threshold else "predict"
        return self._record(mode, m_tuple, value, x, P)

    def _record(
        self,
        mode: Mode,
        measured: tuple[float, float] | None,
        value: float,
        x: list[float] | None = None,
        P: list[list[float]] | None = None,
    ) -> AxisStep:
        """The step's :class:`AxisStep`; ``x`` and ``P``: the state as lists, if at hand."""
        assert self.x is not None
        assert self.P is not None
        if x is None or P is None:
            x, P = self.x[:_DIM_Z].tolist(), self.P[:_DIM_Z, :_DIM_Z].tolist()
        return stored(  # AxisStep(...), for less (one per frame)
            AxisStep,
            mode=mode,
            axis=(x[0], x[1]),
            covariance=((P[0][0], P[0][1]), (P[1][0], P[1][1])),
            measured=measured,
            nis=value,
            threshold=self.threshold,
            missed=self.missed,
        )


def _measurement(z: npt.ArrayLike | None) -> tuple[float, float] | None:
    """``z`` as two finite floats, or ``None`` (no ``z``, or a NaN or infinite one)."""
    if z is None:
        return None
    if isinstance(z, tuple) and len(z) == _DIM_Z and type(z[0]) is float and type(z[1]) is float:
        m = (z[0], z[1])
    else:
        measured = np.asarray(z, dtype=np.float64).reshape(_DIM_Z)
        m = (float(measured[0]), float(measured[1]))
    if not (math.isfinite(m[0]) and math.isfinite(m[1])):
        return None
    return m
