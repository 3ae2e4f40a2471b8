"""Issue 24's cheaper ``SteeringController.decide`` decides as its pure core does.

The reference is the controller's definition in plain calls: the clipped
features through the system (:func:`set_points_from_features`), the
invisible segments filled (:func:`fill_invisible`), and the side the pipe
was last seen on from the mean position of the farthest segment that sees
it. Equal means equal bytes, not close.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.steering import SteeringController, fill_invisible, set_points_from_features


@dataclass
class _Perception:
    features: npt.NDArray[np.float64]
    visible: npt.NDArray[np.bool_]
    status: str = "found"


_rows = st.lists(st.tuples(*[st.floats(-0.2, 1.2)] * 6, st.booleans()), min_size=5, max_size=5)


@settings(max_examples=150, deadline=None)
@given(rows=_rows, fis=st.sampled_from(["paper", "paper_tuned", "direct"]))
def test_decide_is_the_pure_core(rows: list[tuple], fis: str) -> None:
    features = np.array([r[:6] for r in rows], dtype=np.float64)
    visible = np.array([r[6] for r in rows], dtype=bool)
    ctrl = SteeringController(fis=fis)
    decision = ctrl.decide(_Perception(features, visible))
    if visible.sum() < min(ctrl.lost_policy.min_segments, 5):
        assert decision.lost
        return
    expected = fill_invisible(set_points_from_features(ctrl.system, features), visible)
    assert decision.set_points.tobytes() == expected.tobytes()
    far = int(np.flatnonzero(visible)[-1])
    offset = float(np.mean(features[far, 4:6])) - 0.5
    side = 0 if abs(offset) <= 1e-9 else (1 if offset > 0 else -1)
    assert decision.last_side == side


@settings(max_examples=60, deadline=None)
@given(rows=_rows)
def test_a_clipping_system_decides_as_one_given_clipped_features(rows: list[tuple]) -> None:
    # decide() leaves the clip to a system whose range policy is "clip" (the
    # engine's clip is clip_features', bit for bit); a system that refuses
    # out-of-range inputs is handed clipped features.
    features = np.array([r[:6] for r in rows], dtype=np.float64)
    visible = np.array([r[6] for r in rows], dtype=bool)
    clipping = SteeringController()
    assert clipping.system.range_policy == "clip"
    strict = SteeringController(fis=replace(clipping.system, range_policy="error"))
    a = clipping.decide(_Perception(features, visible))
    b = strict.decide(_Perception(features, visible))
    assert a.set_points.tobytes() == b.set_points.tobytes()
    assert a.fired.tolist() == b.fired.tolist()


def _fill_in_numpy(set_points: np.ndarray, visible: np.ndarray) -> np.ndarray:
    """``fill_invisible(method="extrapolate")`` as NumPy calls, the code before issue 24."""
    idx = np.flatnonzero(visible)
    pos = np.arange(visible.size)
    known = set_points[idx]
    out = np.interp(pos, idx, known)

    def slope(x: np.ndarray, y: np.ndarray) -> float:
        dx = x - x.mean()
        return float(np.dot(dx, y - y.mean()) / np.dot(dx, dx))

    low, high = pos < idx[0], pos > idx[-1]
    if low.any():
        out[low] = known[0] + slope(idx[:3], known[:3]) * (pos[low] - idx[0])
    if high.any():
        out[high] = known[-1] + slope(idx[-3:], known[-3:]) * (pos[high] - idx[-1])
    result = np.clip(out, 0.0, 180.0)
    result[idx] = known
    return result


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-50.0, 250.0), st.booleans()), min_size=3, max_size=9).filter(
        lambda rows: 2 <= sum(v for _, v in rows) < len(rows)
    )
)
def test_extrapolation_in_plain_floats_is_the_numpy_procedure(rows: list[tuple]) -> None:
    # fill_invisible walks lists (issue 24): the same bytes as NumPy's interp,
    # mean, dot and clip on the same values.
    set_points = np.array([r[0] for r in rows], dtype=np.float64)
    visible = np.array([r[1] for r in rows], dtype=bool)
    expected = _fill_in_numpy(set_points, visible)
    assert fill_invisible(set_points, visible).tobytes() == expected.tobytes()
