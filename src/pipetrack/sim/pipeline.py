"""Pipeline geometry on the seabed plane: centreline, arc length, gaps, distances.

A pipeline is a centreline in the seabed plane ``z = 0`` given as a polyline
through control points or as a smooth curve through them (a centripetal
Catmull-Rom spline). Positions are ``(x, y)`` in metres, ``x`` across the
envelope and ``y`` along it. Everything here is a pure function on arrays
plus one frozen container, :class:`PipePath`.

Sign conventions
----------------
The signed cross-track distance is positive when a point lies to the
*right* of the pipe's direction of increasing arc length (the side a
vehicle heading along the pipe would call right). For a pipe running
towards ``+y`` that is the ``+x`` side, so it agrees in sign with the
paper's x-drift ``vehicle x - pipeline x``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from pipetrack import _checks
from pipetrack.errors import ScenarioError

__all__ = [
    "PipePath",
    "make_path",
    "mirror_points",
    "point_at",
    "project_points",
    "x_at_y",
]

FloatArray = NDArray[np.float64]

#: Paths with more segments than this are searched block by block (a
#: kilometre of pipe has 100,000 one-centimetre segments); the result is the
#: same, only found without measuring every segment.
_BLOCK_SEGMENTS = 256
_SEARCH_BY_BLOCKS = 8 * _BLOCK_SEGMENTS


@dataclass(frozen=True, eq=False)
class PipePath:
    """A sampled pipeline centreline.

    Attributes
    ----------
    points_m
        ``(n, 2)`` samples ``(x, y)`` along the centreline, in metres. For a
        polyline these include every vertex exactly.
    s_m
        ``(n,)`` cumulative arc length at each sample, ``s_m[0] == 0``.
    buried_m
        Arc-length intervals ``(start, end)`` where the pipe is buried
        (not drawn), sorted and clipped into ``[0, length_m]``.
    diameter_m
        Outer diameter of the pipe.
    """

    points_m: FloatArray
    s_m: FloatArray
    buried_m: tuple[tuple[float, float], ...]
    diameter_m: float

    @cached_property
    def segments(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Segment starts ``(n-1, 2)``, vectors ``(n-1, 2)`` and squared lengths ``(n-1,)``."""
        d = np.diff(self.points_m, axis=0)
        return self.points_m[:-1], d, np.einsum("ij,ij->i", d, d)

    @cached_property
    def _blocks(self) -> tuple[FloatArray, FloatArray]:
        """Bounding boxes ``lo, hi`` ``(n_blocks, 2)`` of each run of 256 segments."""
        n_seg = len(self.points_m) - 1
        starts = np.arange(0, n_seg, _BLOCK_SEGMENTS)
        ends = np.minimum(starts + _BLOCK_SEGMENTS, n_seg)  # the last point of each block
        lo = np.minimum.reduceat(self.points_m[:-1], starts, axis=0)
        hi = np.maximum.reduceat(self.points_m[:-1], starts, axis=0)
        lo = np.minimum(lo, self.points_m[ends])
        hi = np.maximum(hi, self.points_m[ends])
        return lo, hi

    def _block_segments(self, blocks: NDArray[np.intp]) -> NDArray[np.intp]:
        """Indices of the segments of the given blocks, in order."""
        n_seg = len(self.points_m) - 1
        idx = (blocks[:, None] * _BLOCK_SEGMENTS + np.arange(_BLOCK_SEGMENTS)).ravel()
        return idx[idx < n_seg]

    @property
    def length_m(self) -> float:
        """Total arc length in metres."""
        return float(self.s_m[-1])

    def is_buried(self, s_m: FloatArray) -> NDArray[np.bool_]:
        """Whether each arc-length position lies in a buried interval."""
        s = np.asarray(s_m, dtype=np.float64)
        out = np.zeros(s.shape, dtype=bool)
        for start, end in self.buried_m:
            out |= (s >= start) & (s <= end)
        return out


def _as_points(points_m: Sequence[Sequence[float]] | FloatArray, *, name: str) -> FloatArray:
    pts = np.asarray(points_m, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
        raise ScenarioError(
            f"{name}: expected at least 2 points as [[x, y], ...], "
            f"got an array of shape {pts.shape}"
        )
    if not np.all(np.isfinite(pts)):
        bad = int(np.argmax(~np.all(np.isfinite(pts), axis=1)))
        raise ScenarioError(f"{name}[{bad}]: expected finite coordinates, got {pts[bad].tolist()}")
    seg = np.hypot(*np.diff(pts, axis=0).T)
    if np.any(seg <= 1e-9):
        bad = int(np.argmax(seg <= 1e-9))
        raise ScenarioError(
            f"{name}[{bad + 1}]: expected a point distinct from the one before, "
            f"got {pts[bad + 1].tolist()} twice"
        )
    return pts


def _catmull_rom(pts: FloatArray, spacing_m: float) -> FloatArray:
    """Sample a centripetal Catmull-Rom spline through every point."""
    ext = np.vstack([2 * pts[0] - pts[1], pts, 2 * pts[-1] - pts[-2]])
    out: list[FloatArray] = [pts[:1]]
    for i in range(1, len(ext) - 2):
        p0, p1, p2, p3 = ext[i - 1], ext[i], ext[i + 1], ext[i + 2]
        t0 = 0.0
        t1 = t0 + float(np.hypot(*(p1 - p0))) ** 0.5
        t2 = t1 + float(np.hypot(*(p2 - p1))) ** 0.5
        t3 = t2 + float(np.hypot(*(p3 - p2))) ** 0.5
        chord = float(np.hypot(*(p2 - p1)))
        n = max(2, int(np.ceil(chord / spacing_m)) + 1)
        t = np.linspace(t1, t2, n)[1:, None]
        a1 = (t1 - t) / (t1 - t0) * p0 + (t - t0) / (t1 - t0) * p1
        a2 = (t2 - t) / (t2 - t1) * p1 + (t - t1) / (t2 - t1) * p2
        a3 = (t3 - t) / (t3 - t2) * p2 + (t - t2) / (t3 - t2) * p3
        b1 = (t2 - t) / (t2 - t0) * a1 + (t - t0) / (t2 - t0) * a2
        b2 = (t3 - t) / (t3 - t1) * a2 + (t - t1) / (t3 - t1) * a3
        c = (t2 - t) / (t2 - t1) * b1 + (t - t1) / (t2 - t1) * b2
        c[-1] = p2  # land exactly on the control point
        out.append(c)
    return np.vstack(out)


def _densify(pts: FloatArray, spacing_m: float) -> FloatArray:
    """Insert samples along each polyline segment, keeping every vertex."""
    out: list[FloatArray] = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        n = max(1, int(np.ceil(float(np.hypot(*(b - a))) / spacing_m)))
        t = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
        seg = a + t * (b - a)
        seg[-1] = b
        out.append(seg)
    return np.vstack(out)


def make_path(
    points_m: Sequence[Sequence[float]] | FloatArray,
    *,
    shape: str = "polyline",
    diameter_m: float = 0.08,
    gaps_m: Sequence[Sequence[float]] = (),
    spacing_m: float = 0.01,
    name: str = "pipeline.points_m",
    gaps_name: str = "pipeline.gaps_m",
) -> PipePath:
    """Build a sampled centreline from control points.

    Parameters
    ----------
    points_m
        Control points ``[[x, y], ...]`` in metres (at least 2).
    shape
        ``"polyline"`` (straight segments through the points; every vertex is
        kept exactly) or ``"smooth"`` (centripetal Catmull-Rom spline through
        every point).
    diameter_m
        Outer diameter of the pipe, metres.
    gaps_m
        Arc-length intervals ``[start, end]`` (metres from the first point)
        where the pipe is buried.
    spacing_m
        Maximum distance between samples.
    name, gaps_name
        Keys of the points and of the gaps named in error messages.

    Returns
    -------
    PipePath
    """
    pts = _as_points(points_m, name=name)
    _checks.number("spacing_m", spacing_m, low=0, low_open=True, error=ScenarioError)
    if shape == "polyline":
        dense = _densify(pts, spacing_m)
    elif shape == "smooth":
        dense = _catmull_rom(pts, spacing_m) if len(pts) > 2 else _densify(pts, spacing_m)
    else:
        key = f"{name.rpartition('.')[0] or 'pipeline'}.shape"
        _checks.fail(key, "'polyline' or 'smooth'", shape, error=ScenarioError)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(dense, axis=0).T))])
    length = float(s[-1])
    gaps: list[tuple[float, float]] = []
    for i, gap in enumerate(gaps_m):
        if len(gap) != 2 or not gap[0] < gap[1]:
            raise ScenarioError(
                f"{gaps_name}[{i}]: expected [start_m, end_m] with start < end, got {list(gap)}"
            )
        start, end = max(0.0, float(gap[0])), min(length, float(gap[1]))
        if start >= length or end <= 0:
            raise ScenarioError(
                f"{gaps_name}[{i}]: expected an interval that overlaps the pipe "
                f"(0 to {length:.3f} m of arc length), got {list(gap)}, outside the pipe"
            )
        gaps.append((start, end))
    return PipePath(
        points_m=dense, s_m=s, buried_m=tuple(sorted(gaps)), diameter_m=float(diameter_m)
    )


def mirror_points(points_m: FloatArray, width_m: float) -> FloatArray:
    """Mirror ``(x, y)`` points about the envelope's centre line ``x = width_m / 2``."""
    out = np.array(points_m, dtype=np.float64, copy=True)
    out[..., 0] = width_m - out[..., 0]
    return out


def point_at(path: PipePath, s_m: FloatArray | float) -> tuple[FloatArray, FloatArray]:
    """Position and unit tangent at arc-length positions.

    Parameters
    ----------
    path
        The centreline.
    s_m
        Arc-length positions (clipped into ``[0, length]``).

    Returns
    -------
    xy, tangent
        Arrays of shape ``s.shape + (2,)``.
    """
    s = np.clip(np.asarray(s_m, dtype=np.float64), 0.0, path.length_m)
    idx = np.clip(np.searchsorted(path.s_m, s, side="right") - 1, 0, len(path.s_m) - 2)
    a, b = path.points_m[idx], path.points_m[idx + 1]
    ds = (path.s_m[idx + 1] - path.s_m[idx])[..., None]
    t = (s - path.s_m[idx])[..., None] / ds
    tangent = (b - a) / ds
    return a + t * (b - a), tangent


def project_points(path: PipePath, xy_m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Nearest point on the centreline for each query point.

    Parameters
    ----------
    path
        The centreline.
    xy_m
        ``(..., 2)`` query points.

    Returns
    -------
    s_m, cross_track_m
        Arc length of the nearest centreline point and the signed distance
        to it (positive to the right of the direction of increasing arc
        length); shapes ``xy_m.shape[:-1]``.
    """
    q = np.asarray(xy_m, dtype=np.float64)
    flat = q.reshape(-1, 2)
    if len(path.s_m) - 1 > _SEARCH_BY_BLOCKS:
        out = [_project_one_by_blocks(path, xy) for xy in flat]
        s_out = np.array([o[0] for o in out], dtype=np.float64)
        d_out = np.array([o[1] for o in out], dtype=np.float64)
        return s_out.reshape(q.shape[:-1]), d_out.reshape(q.shape[:-1])
    a, d, dd = path.segments
    return _project(flat, a, d, dd, path.s_m[:-1], q.shape[:-1])


def _project_one_by_blocks(path: PipePath, xy: FloatArray) -> tuple[float, float]:
    """:func:`project_points` of one point, measuring only the blocks that can be nearest."""
    lo, hi = path._blocks
    gap = np.maximum(np.maximum(lo - xy, xy - hi), 0.0)
    lower2 = np.einsum("ij,ij->i", gap, gap)
    # any point of a block bounds its distance from above: the block's first one
    first = path.points_m[: len(path.points_m) - 1 : _BLOCK_SEGMENTS] - xy
    upper2 = float(np.min(np.einsum("ij,ij->i", first, first)))
    seg = path._block_segments(np.flatnonzero(lower2 <= upper2 * (1.0 + 1e-9) + 1e-18))
    a, d, dd = (v[seg] for v in path.segments)
    s, signed = _project(xy[None, :], a, d, dd, path.s_m[seg], (1,))
    return float(s[0]), float(signed[0])


def _project(
    flat: FloatArray,
    a: FloatArray,
    d: FloatArray,
    dd: FloatArray,
    s_start: FloatArray,
    shape: tuple[int, ...],
) -> tuple[FloatArray, FloatArray]:
    """Nearest point of each ``(n, 2)`` point among segments ``a + t d`` (arc ``s_start``)."""
    rel = flat[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("nij,ij->ni", rel, d) / dd, 0.0, 1.0)
    foot = a[None] + t[..., None] * d[None]
    dist2 = np.sum((flat[:, None, :] - foot) ** 2, axis=-1)
    k = np.argmin(dist2, axis=1)
    rows = np.arange(len(flat))
    tk = t[rows, k]
    seg_len = np.sqrt(dd[k])
    s = s_start[k] + tk * seg_len
    dk = d[k] / seg_len[:, None]
    right = np.stack([dk[:, 1], -dk[:, 0]], axis=1)
    rel_k = flat - foot[rows, k]
    side = np.einsum("ij,ij->i", rel_k, right)
    # distance to the nearest point, signed by the side (beyond an end the
    # nearest point is the end itself and the distance is Euclidean)
    signed = np.where(side < 0, -1.0, 1.0) * np.hypot(rel_k[:, 0], rel_k[:, 1])
    return s.reshape(shape), signed.reshape(shape)


def x_at_y(path: PipePath, y_m: float, *, near_x_m: float) -> float:
    """The pipeline's x where it crosses the row ``y = y_m``.

    This is the paper's "actual location x-axis": the pipe's x at the step's
    y. When the pipe crosses that row more than once, the crossing nearest
    ``near_x_m`` is returned; when it does not cross it, NaN.

    Parameters
    ----------
    path
        The centreline.
    y_m
        The row.
    near_x_m
        Tie-break: the x the crossing should be nearest to (the vehicle's).

    Returns
    -------
    float
        Metres, or NaN.
    """
    p = path.points_m
    if len(p) - 1 > _SEARCH_BY_BLOCKS:
        # only the blocks whose y-range holds the row can cross it
        blo, bhi = path._blocks
        seg = path._block_segments(np.flatnonzero((blo[:, 1] <= y_m) & (y_m <= bhi[:, 1])))
    else:
        seg = np.arange(len(p) - 1)
    y0, y1 = p[seg, 1], p[seg + 1, 1]
    lo, hi = np.minimum(y0, y1), np.maximum(y0, y1)
    hit = (lo <= y_m) & (y_m <= hi) & (hi > lo)
    if not np.any(hit):
        return float("nan")
    idx = seg[np.flatnonzero(hit)]
    y0 = p[:-1, 1]
    y1 = p[1:, 1]
    t = (y_m - y0[idx]) / (y1[idx] - y0[idx])
    xs = p[idx, 0] + t * (p[idx + 1, 0] - p[idx, 0])
    return float(xs[np.argmin(np.abs(xs - near_x_m))])
