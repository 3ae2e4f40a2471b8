"""Underwater image formation: attenuation, backscatter and light.

The model is the revised one of Akkaynak & Treibitz (CVPR 2018), per colour
channel ``c`` with ``R`` the range along the line of sight in metres::

    I_c = J_c * exp(-beta_D_c * R) + B_inf_c * (1 - exp(-beta_B_c * R))

where ``J_c`` is the radiance leaving the surface. pipetrack computes
``J_c = albedo_c * E_c`` from two light sources:

* ambient (downwelling) light, filtered by ``depth_m`` metres of water on
  its way down: ``E_amb_c = ambient * exp(-beta_D_c * depth_m)``, falling on a
  surface with normal ``n`` as ``E_amb_c * (1 + n_z) / 2`` (a uniform sky);
* the vehicle's lamp at the camera: ``E_lamp_c = lamp * cone(alpha) *
  cos(incidence) * exp(-beta_D_c * R) / R**2`` (irradiance ``lamp`` at 1 m on
  the axis; ``cone(alpha) = exp(-(alpha / lamp_cone)**2)`` for the angle
  ``alpha`` off the optical axis), the Jaffe-McGlamery fall-off of
  ``domain-facts.md``.

The veiling light is ``B_inf_c = veiling_c * (E_amb_c + lamp_backscatter *
lamp)``: the water's own colour lit by the ambient light and a share of the
lamp. A lens vignetting factor ``1 - vignetting * r**2`` (``r`` = distance
from the image centre over the half-diagonal) multiplies the whole image.

The Jerlov presets give the per-metre surviving-light ratios ``N`` of the
UWCNN synthesis work (Li, Anwar & Porikli, Pattern Recognition 2020), quoted
in ``domain-facts.md``: ``beta = -ln N``. The veiling colours are
pipetrack's visual choice (blue open ocean to green-brown turbid coast), not
measurements. Colours here are (R, G, B); image arrays are BGR.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "JERLOV_N_RGB",
    "JERLOV_TYPES",
    "JERLOV_VEILING_RGB",
    "WaterOptics",
    "ambient_irradiance",
    "direct_transmission",
    "lamp_geometry",
    "lamp_irradiance",
    "vignetting_factor",
]

FloatArray = NDArray[np.float64]

#: Per-metre surviving-light ratio N (R, G, B) per Jerlov water type
#: (Li, Anwar & Porikli 2020, as quoted in domain-facts.md).
JERLOV_N_RGB: dict[str, tuple[float, float, float]] = {
    "I": (0.805, 0.961, 0.982),
    "III": (0.750, 0.885, 0.890),
    "3C": (0.710, 0.820, 0.800),
    "5C": (0.670, 0.730, 0.670),
    "9C": (0.550, 0.460, 0.290),
}

#: Veiling-light colour (R, G, B) per unit of light, pipetrack's visual preset.
JERLOV_VEILING_RGB: dict[str, tuple[float, float, float]] = {
    "I": (0.04, 0.30, 0.55),
    "III": (0.06, 0.34, 0.50),
    "3C": (0.10, 0.40, 0.40),
    "5C": (0.14, 0.42, 0.33),
    "9C": (0.20, 0.40, 0.24),
}

JERLOV_TYPES: tuple[str, ...] = tuple(JERLOV_N_RGB)


@dataclass(frozen=True)
class WaterOptics:
    """Per-channel optical constants of one water body, in BGR order.

    Attributes
    ----------
    beta_d_bgr
        Direct-signal attenuation per metre.
    beta_b_bgr
        Backscatter coefficient per metre.
    veiling_bgr
        Veiling-light colour per unit of light.
    """

    beta_d_bgr: tuple[float, float, float]
    beta_b_bgr: tuple[float, float, float]
    veiling_bgr: tuple[float, float, float]

    @classmethod
    def from_values(
        cls,
        *,
        jerlov: str,
        beta_d_rgb_per_m: tuple[float, float, float] | None = None,
        beta_b_rgb_per_m: tuple[float, float, float] | None = None,
        veiling_rgb: tuple[float, float, float] | None = None,
    ) -> WaterOptics:
        """Constants of a Jerlov preset, each optionally overridden.

        Parameters
        ----------
        jerlov
            One of :data:`JERLOV_TYPES`.
        beta_d_rgb_per_m, beta_b_rgb_per_m, veiling_rgb
            Overrides in (R, G, B) order; ``beta_b`` defaults to ``beta_d``.
        """
        beta_preset = tuple(-float(np.log(n)) for n in JERLOV_N_RGB[jerlov])
        bd = beta_d_rgb_per_m if beta_d_rgb_per_m is not None else beta_preset
        bb = beta_b_rgb_per_m if beta_b_rgb_per_m is not None else bd
        vl = veiling_rgb if veiling_rgb is not None else JERLOV_VEILING_RGB[jerlov]
        return cls(
            beta_d_bgr=(float(bd[2]), float(bd[1]), float(bd[0])),
            beta_b_bgr=(float(bb[2]), float(bb[1]), float(bb[0])),
            veiling_bgr=(float(vl[2]), float(vl[1]), float(vl[0])),
        )

    @property
    def beta_d(self) -> FloatArray:
        """``beta_D`` as a (3,) BGR array."""
        return np.asarray(self.beta_d_bgr, dtype=np.float64)

    @property
    def beta_b(self) -> FloatArray:
        """``beta_B`` as a (3,) BGR array."""
        return np.asarray(self.beta_b_bgr, dtype=np.float64)

    @property
    def veiling(self) -> FloatArray:
        """Veiling colour as a (3,) BGR array."""
        return np.asarray(self.veiling_bgr, dtype=np.float64)


def direct_transmission(range_m: FloatArray, beta_per_m: FloatArray) -> FloatArray:
    """``exp(-beta * R)`` per channel; shape ``range.shape + (3,)``."""
    r = np.asarray(range_m, dtype=np.float64)[..., None]
    out: FloatArray = np.exp(-r * np.asarray(beta_per_m, dtype=np.float64))
    return out


def ambient_irradiance(ambient: float, depth_m: float, beta_d: FloatArray) -> FloatArray:
    """Ambient light reaching the seabed through ``depth_m`` of water, (3,)."""
    out: FloatArray = ambient * np.exp(-depth_m * np.asarray(beta_d, dtype=np.float64))
    return out


def lamp_irradiance(
    range_m: FloatArray,
    off_axis_rad: FloatArray,
    cos_incidence: FloatArray,
    *,
    lamp: float,
    cone_deg: float,
    beta_d: FloatArray,
) -> FloatArray:
    """Irradiance from the lamp at the camera on a surface point.

    Parameters
    ----------
    range_m
        Lamp-to-surface distance.
    off_axis_rad
        Angle between the ray and the camera's optical axis.
    cos_incidence
        Cosine of the angle between the surface normal and the ray back to
        the lamp (clipped at 0: surfaces facing away get nothing).
    lamp
        Irradiance at 1 m on the axis, in the units of the ambient light.
    cone_deg
        Angle off the axis at which the lamp falls to ``1/e``.
    beta_d
        (3,) attenuation per metre, BGR.

    Returns
    -------
    ndarray
        ``range.shape + (3,)``.
    """
    r = np.maximum(np.asarray(range_m, dtype=np.float64), 1e-3)
    geom = lamp_geometry(r, off_axis_rad, cos_incidence, lamp=lamp, cone_deg=cone_deg)
    out: FloatArray = geom[..., None] * np.exp(-r[..., None] * np.asarray(beta_d))
    return out


def lamp_geometry(
    range_m: NDArray[np.floating[Any]],
    off_axis_rad: NDArray[np.floating[Any]],
    cos_incidence: NDArray[np.floating[Any]],
    *,
    lamp: float,
    cone_deg: float,
) -> NDArray[np.floating[Any]]:
    """The lamp's irradiance before attenuation: ``lamp * cone * cos / R**2`` (dtype kept)."""
    r = np.maximum(range_m, 1e-3)
    cone = np.exp(-((off_axis_rad / np.radians(cone_deg)) ** 2))
    out: NDArray[np.floating[Any]] = lamp * cone * np.clip(cos_incidence, 0.0, None) / r**2
    return out


def vignetting_factor(height_px: int, width_px: int, strength: float) -> FloatArray:
    """Lens fall-off ``1 - strength * r**2`` with ``r`` = radius / half-diagonal."""
    rows = (np.arange(height_px, dtype=np.float64) - (height_px - 1) / 2) / (height_px / 2)
    cols = (np.arange(width_px, dtype=np.float64) - (width_px - 1) / 2) / (width_px / 2)
    r2 = (rows[:, None] ** 2 * height_px**2 + cols[None, :] ** 2 * width_px**2) / (
        height_px**2 + width_px**2
    )
    out: FloatArray = np.clip(1.0 - strength * r2, 0.0, 1.0)
    return out
