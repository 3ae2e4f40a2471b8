"""Scores of a predicted pipe mask against a true one, and the found / missed judgement.

These functions judge any segmenter (``perceive``'s kept region today, a
learned one later) on labelled images; they take two masks and know nothing
of files or of how the prediction was made. Both masks are bool (H, W)
arrays of the same shape, indexed (row, col); a true mask with no pixel is a
*negative*: no pipe in view.

Per image (``W`` = width, ``H`` = height, in pixels):

**IoU**
    ``|pred & true| / |pred | true|``; 1.0 when both are empty (they agree).
**hit rows**
    Of the rows the true mask crosses (holding at least one true pixel), the
    fraction in which the predicted mask's centre lies within
    ``hit_tol_frac x W`` (default :data:`HIT_TOL_FRAC` = 0.06) of the true
    mask's centre, ``|c_pred - c_true| <= 0.06 W``. A row's *centre* is the
    mean column of the mask's pixels in that row: the first moment, as
    perception's position features x5 and x6 weigh the pipe pixels of a
    half-segment, so it is the position the steering would act on. A row
    without predicted pixels is not hit. A row the true pipe crosses twice
    (a curve that turns back, two stretches side by side) has its centre
    between them, for both masks alike: a prediction that holds one
    stretch only is off there. ``nan`` for a negative.
**false rows**
    The fraction of the image's ``H`` rows that hold a *far* predicted
    pixel: one whose Euclidean distance to the nearest true pixel exceeds
    ``false_tol_frac x H`` (default :data:`FALSE_TOL_FRAC` = 0.08), from
    OpenCV's exact distance transform. On a negative every predicted pixel
    is far, so false rows is the fraction of rows holding any mask. An
    empty prediction has no false rows.

:func:`judge` turns a score and the segmenter's status into ok or miss: a
negative is ok when its status is ``"lost"``; a pipe image when its status
is not ``"lost"`` (``"found"`` or ``"low_confidence"``: the steering acts on
both), hit rows >= :data:`MIN_HIT_ROWS` (0.60) and false rows <=
:data:`MAX_FALSE_ROWS` (0.15), the per-image goal of issue 19.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

import cv2
import numpy as np

from pipetrack import _checks
from pipetrack.errors import ConfigError, ImageError

__all__ = [
    "FALSE_TOL_FRAC",
    "HIT_TOL_FRAC",
    "MAX_FALSE_ROWS",
    "MIN_HIT_ROWS",
    "Judgement",
    "MaskScore",
    "false_rows",
    "hit_rows",
    "iou",
    "judge",
    "score_mask",
]

#: Hit rows: the predicted centre lies within this fraction of the width of the true one.
HIT_TOL_FRAC = 0.06
#: False rows: a predicted pixel farther than this fraction of the height from the pipe.
FALSE_TOL_FRAC = 0.08
#: :func:`judge`: a pipe image needs at least this share of hit rows...
MIN_HIT_ROWS = 0.60
#: ... and at most this share of false rows.
MAX_FALSE_ROWS = 0.15

_STATUSES = ("found", "low_confidence", "lost")


def _check_masks(pred: object, truth: object) -> tuple[np.ndarray, np.ndarray]:
    """Both masks as bool 2-D arrays of one shape, else :class:`ImageError`."""
    out = []
    for name, mask in (("pred", pred), ("truth", truth)):
        if not isinstance(mask, np.ndarray):
            kind = type(mask).__name__
            raise ImageError(f"{name}: expected a bool numpy array (H, W), got {kind}")
        if mask.dtype != np.bool_:
            raise ImageError(
                f"{name}: expected a bool mask, got dtype {mask.dtype} "
                "(convert it yourself, e.g. mask > 0, so the mapping is explicit)"
            )
        if mask.ndim != 2 or 0 in mask.shape:
            raise ImageError(
                f"{name}: expected a non-empty 2-D mask (H, W), got shape {mask.shape}"
            )
        out.append(mask)
    if out[0].shape != out[1].shape:
        raise ImageError(
            f"pred: shape {out[0].shape} differs from truth's {out[1].shape}; expected the same"
        )
    return out[0], out[1]


def _row_centres(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels per row (int64 (H,)) and the mean column of each row (``nan`` where empty)."""
    counts = np.count_nonzero(mask, axis=1)
    sums = mask.astype(np.float64) @ np.arange(mask.shape[1], dtype=np.float64)
    centres = np.full(mask.shape[0], np.nan)
    np.divide(sums, counts, out=centres, where=counts > 0)
    return counts, centres


def _hit_mask(pred: np.ndarray, truth: np.ndarray, tol_frac: float) -> np.ndarray:
    """bool (H,): rows the truth crosses whose predicted centre is within the tolerance."""
    p_counts, p_centres = _row_centres(pred)
    t_counts, t_centres = _row_centres(truth)
    both = (p_counts > 0) & (t_counts > 0)
    hit = np.zeros(pred.shape[0], bool)
    hit[both] = np.abs(p_centres[both] - t_centres[both]) <= tol_frac * pred.shape[1]
    return hit


def _false_mask(pred: np.ndarray, truth: np.ndarray, tol_frac: float) -> np.ndarray:
    """bool (H,): rows holding a predicted pixel farther than the tolerance from the truth."""
    if not pred.any() or not truth.any():
        return np.asarray(pred.any(axis=1))
    # distance of every pixel to the nearest true pixel (the zeros of ~truth), exact L2
    outside = np.logical_not(truth).view(np.uint8)
    dist = cv2.distanceTransform(outside, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    far = pred & (dist > tol_frac * pred.shape[0])
    return np.asarray(far.any(axis=1))


def iou(pred: np.ndarray, truth: np.ndarray) -> float:
    """Intersection over union of two masks.

    Parameters
    ----------
    pred, truth
        bool (H, W) masks of the same shape.

    Returns
    -------
    float
        ``|pred & truth| / |pred | truth|`` in [0, 1]; 1.0 when both are
        empty. Symmetric in its arguments.

    Raises
    ------
    ImageError
        If a mask is not a non-empty bool 2-D array, or the shapes differ.
    """
    pred, truth = _check_masks(pred, truth)
    union = np.count_nonzero(pred | truth)
    if union == 0:
        return 1.0
    return float(np.count_nonzero(pred & truth) / union)


def hit_rows(pred: np.ndarray, truth: np.ndarray, *, tol_frac: float = HIT_TOL_FRAC) -> float:
    """Fraction of the rows the true pipe crosses in which the prediction's centre is on it.

    Parameters
    ----------
    pred, truth
        bool (H, W) masks of the same shape.
    tol_frac
        A row is hit when the mean column of its predicted pixels lies within
        ``tol_frac x W`` of the mean column of its true pixels (default
        :data:`HIT_TOL_FRAC`); in [0, 1].

    Returns
    -------
    float
        In [0, 1]; ``nan`` when ``truth`` is empty (a negative: nothing to hit).

    Raises
    ------
    ImageError
        If a mask is not a non-empty bool 2-D array, or the shapes differ.
    ConfigError
        If ``tol_frac`` is not a number in [0, 1].
    """
    pred, truth = _check_masks(pred, truth)
    tol = _checks.number("tol_frac", tol_frac, low=0, high=1)
    n_true = np.count_nonzero(truth.any(axis=1))
    if n_true == 0:
        return math.nan
    return float(np.count_nonzero(_hit_mask(pred, truth, tol)) / n_true)


def false_rows(pred: np.ndarray, truth: np.ndarray, *, tol_frac: float = FALSE_TOL_FRAC) -> float:
    """Fraction of the image's rows holding predicted pixels far from the true pipe.

    Parameters
    ----------
    pred, truth
        bool (H, W) masks of the same shape.
    tol_frac
        A predicted pixel is far when its Euclidean distance to the nearest
        true pixel exceeds ``tol_frac x H`` (default :data:`FALSE_TOL_FRAC`);
        every predicted pixel is far when ``truth`` is empty. In [0, 1].

    Returns
    -------
    float
        (rows holding at least one far predicted pixel) / H, in [0, 1]; 0.0
        for an empty prediction.

    Raises
    ------
    ImageError
        If a mask is not a non-empty bool 2-D array, or the shapes differ.
    ConfigError
        If ``tol_frac`` is not a number in [0, 1].
    """
    pred, truth = _check_masks(pred, truth)
    tol = _checks.number("tol_frac", tol_frac, low=0, high=1)
    return float(np.count_nonzero(_false_mask(pred, truth, tol)) / pred.shape[0])


@dataclass(frozen=True)
class MaskScore:
    """The scores of one predicted mask against the true one (see the module docstring).

    Attributes
    ----------
    iou
        Intersection over union, in [0, 1] (1.0 when both masks are empty).
    hit_rows
        ``n_hit_rows / n_true_rows``, in [0, 1]; ``nan`` for a negative.
    false_rows
        ``n_false_rows / n_rows``, in [0, 1].
    n_rows
        The image's height H.
    n_true_rows
        Rows holding true pixels (0: a negative).
    n_hit_rows
        Rows the truth crosses whose predicted centre is within the tolerance.
    n_false_rows
        Rows holding a predicted pixel farther than the tolerance from the truth.
    n_pred_rows
        Rows holding predicted pixels.
    """

    iou: float
    hit_rows: float
    false_rows: float
    n_rows: int
    n_true_rows: int
    n_hit_rows: int
    n_false_rows: int
    n_pred_rows: int

    @property
    def negative(self) -> bool:
        """True when the true mask is empty (no pipe in view)."""
        return self.n_true_rows == 0

    def to_dict(self) -> dict[str, float | int]:
        """The scores as a plain dict (JSON-ready except ``nan``)."""
        return asdict(self)


def score_mask(
    pred: np.ndarray,
    truth: np.ndarray,
    *,
    hit_tol_frac: float = HIT_TOL_FRAC,
    false_tol_frac: float = FALSE_TOL_FRAC,
) -> MaskScore:
    """IoU, hit rows and false rows of a predicted mask, in one pass.

    Parameters
    ----------
    pred, truth
        bool (H, W) masks of the same shape; an empty ``truth`` is a negative.
    hit_tol_frac
        Tolerance of :func:`hit_rows`, a fraction of the width.
    false_tol_frac
        Tolerance of :func:`false_rows`, a fraction of the height.

    Returns
    -------
    MaskScore
        The scores and the row counts behind them.

    Raises
    ------
    ImageError
        If a mask is not a non-empty bool 2-D array, or the shapes differ.
    ConfigError
        If a tolerance is not a number in [0, 1].
    """
    pred, truth = _check_masks(pred, truth)
    hit_tol = _checks.number("hit_tol_frac", hit_tol_frac, low=0, high=1)
    false_tol = _checks.number("false_tol_frac", false_tol_frac, low=0, high=1)
    n_rows = pred.shape[0]
    n_true = int(np.count_nonzero(truth.any(axis=1)))
    n_hit = int(np.count_nonzero(_hit_mask(pred, truth, hit_tol)))
    n_false = int(np.count_nonzero(_false_mask(pred, truth, false_tol)))
    return MaskScore(
        iou=iou(pred, truth),
        hit_rows=n_hit / n_true if n_true else math.nan,
        false_rows=n_false / n_rows,
        n_rows=n_rows,
        n_true_rows=n_true,
        n_hit_rows=n_hit,
        n_false_rows=n_false,
        n_pred_rows=int(np.count_nonzero(pred.any(axis=1))),
    )


@dataclass(frozen=True)
class Judgement:
    """Whether a segmenter got one labelled image right, and why not.

    Attributes
    ----------
    ok
        True when the image counts as a success (see :func:`judge`).
    reason
        Empty when ``ok``; else what failed, with the figures.
    """

    ok: bool
    reason: str

    def to_dict(self) -> dict[str, bool | str]:
        """The judgement as a plain dict."""
        return asdict(self)


def judge(
    score: MaskScore,
    status: Literal["found", "low_confidence", "lost"],
    *,
    min_hit_rows: float = MIN_HIT_ROWS,
    max_false_rows: float = MAX_FALSE_ROWS,
) -> Judgement:
    """Ok or miss for one image, from its scores and the segmenter's status.

    Parameters
    ----------
    score
        :func:`score_mask` of the prediction.
    status
        The segmenter's status for the image: ``"found"``, ``"low_confidence"``
        or ``"lost"``.
    min_hit_rows
        A pipe image needs ``score.hit_rows >= min_hit_rows`` (default
        :data:`MIN_HIT_ROWS`).
    max_false_rows
        ... and ``score.false_rows <= max_false_rows`` (default
        :data:`MAX_FALSE_ROWS`).

    Returns
    -------
    Judgement
        A negative is ok when ``status == "lost"``; a pipe image when the
        status is not ``"lost"`` and both row shares meet their bounds.

    Raises
    ------
    ConfigError
        If ``score`` is not a :class:`MaskScore`, the status is unknown or a
        bound is not a number in [0, 1].
    """
    if not isinstance(score, MaskScore):
        raise ConfigError(f"score: expected a MaskScore, got {type(score).__name__}")
    if status not in _STATUSES:
        raise ConfigError(f"status: expected one of {_STATUSES}, got {status!r}")
    low = _checks.number("min_hit_rows", min_hit_rows, low=0, high=1)
    high = _checks.number("max_false_rows", max_false_rows, low=0, high=1)
    if score.negative:
        if status == "lost":
            return Judgement(True, "")
        return Judgement(False, f"no pipe in view, but the status is {status!r}")
    reasons = []
    if status == "lost":
        reasons.append("lost")
    if not score.hit_rows >= low:
        reasons.append(f"hit rows {score.hit_rows:.2f} < {low:.2f}")
    if not score.false_rows <= high:
        reasons.append(f"false rows {score.false_rows:.2f} > {high:.2f}")
    return Judgement(not reasons, "; ".join(reasons))
