"""Sea-like randomized scenes for training and testing perception (issue 19).

:func:`render_sample` draws one 2.5-D scene from ``(seed, index)``: a seabed
(sand, ripples, mud, gravel, rock, seagrass, shell) with texture at several
scales, a pipe or cable (steel, coated, concrete, fouled; thin to half the
frame; straight or curved; joints and anodes; partly buried) seen from nadir
to strongly oblique, or a large pipe standing proud of the seabed in an
oblique side view (:mod:`pipetrack.synth.proud`), distractors (ropes, fish,
divers, shadows, a housing band, text overlays, letterboxes), lamps,
caustics, water (veiling light, backscatter, marine snow, colour casts) and
camera effects (vignetting, white balance, blur, noise, JPEG).
:func:`write_dataset` writes many in parallel, reproducibly.

This package may import :mod:`pipetrack.vision`; ``vision`` never imports it.
"""

from __future__ import annotations

from pipetrack.synth.dataset import write_dataset
from pipetrack.synth.sample import DEFAULT_SHAPE, SynthSample, render_sample

__all__ = ["DEFAULT_SHAPE", "SynthSample", "render_sample", "write_dataset"]
