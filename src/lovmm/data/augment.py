"""Training-sample augmentations (the ``augmentation`` plugin registry).

An augmentation is a callable ``aug(sample, rng) -> sample`` on the sample dict of
``lovmm.data.episode`` (numpy arrays or torch tensors; the output has the input's types). It is
deterministic given the ``numpy.random.Generator`` it is handed, so a Dataset that derives the
generator from a seed reproduces its samples exactly.

Registered:

- ``none``: the sample unchanged.
- ``se2``: a random rotation about the image centre plus a translation of the pick and place
  images, with ``pick_px``, ``place_px`` and the yaw labels transformed along; a transform that
  would push a label out of the image is rejected and another one drawn (Transporter's recipe).
  A sample's ``place_fine`` (the place image at an SE(3) head's finer resolution) turns with
  its place image; ``photometric`` leaves it as it is.
- ``photometric``: lighting (per-channel gain), brightness, contrast, Gaussian noise and blur on
  the RGB channels; the height channel stays physical (metres).
- ``compose``: several of the above in order; a list in a config builds one
  (``augmentations: [se2, photometric]``).

Geometry follows ``lovmm.geometry``: rows run along the workspace x axis and columns along y,
yaw is counter-clockwise from +x toward +y. Rotating the scene by ``phi`` therefore maps a pixel
offset ``(dr, dc)`` to ``(cos phi dr - sin phi dc, sin phi dr + cos phi dc)`` and adds ``phi``
to every absolute yaw. The place labels are the rotation from pick to place, R = R_place R_pick^-1
(extrinsic X-Y-Z Euler angles); turning the pick image by ``a0`` and the place image by ``a1``
makes it Rz(a1) R Rz(-a0), whose roll and pitch differ from R's whenever ``a0`` is not 0.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy import ndimage

from lovmm import geometry
from lovmm.registry import AUGMENTATIONS, RegistryError

Sample = dict[str, Any]
AugmentationSpec = str | Mapping[str, Any] | Sequence[str | Mapping[str, Any]] | None


# --- numpy / torch interchange --------------------------------------------------------------


def _as_numpy(x: Any) -> np.ndarray:
    """A numpy view/copy of an array or tensor."""
    if hasattr(x, "detach"):  # torch.Tensor, without importing torch here
        return x.detach().cpu().numpy()
    return np.asarray(x)


def _like(value: np.ndarray, reference: Any) -> Any:
    """``value`` converted back to the type, dtype and device of ``reference``."""
    if hasattr(reference, "detach"):
        import torch

        return torch.as_tensor(np.ascontiguousarray(value)).to(device=reference.device, dtype=reference.dtype)
    if isinstance(reference, np.ndarray):
        return np.asarray(value, dtype=reference.dtype)
    if isinstance(reference, np.generic):
        return reference.dtype.type(value)
    return type(reference)(value) if isinstance(reference, (int, float)) else value


def same_workspace(sample: Mapping[str, Any]) -> bool:
    """Whether pick and place images show one workspace (the place image is the pick image)."""
    a, b = sample["pick_img"], sample["place_img"]
    if a is b:
        return True
    a, b = _as_numpy(a), _as_numpy(b)
    return a.shape == b.shape and bool(np.array_equal(a, b))


# --- SE(2) -----------------------------------------------------------------------------------


def _rotation(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def transform_pixel(
    pixel: Sequence[float], angle: float, translation: Sequence[float], shape: tuple[int, int]
) -> tuple[int, int]:
    """The pixel a (row, col) pixel moves to under a rotation about the image centre and a shift."""
    pivot = np.array(shape, dtype=np.float64) / 2.0
    centre = np.asarray(pixel, dtype=np.float64) + 0.5
    moved = _rotation(angle) @ (centre - pivot) + pivot + np.asarray(translation, dtype=np.float64)
    return int(math.floor(moved[0])), int(math.floor(moved[1]))


def warp_image(image: np.ndarray, angle: float, translation: Sequence[float]) -> np.ndarray:
    """Rotate a (C, H, W) image about its centre by ``angle`` and shift it by ``translation`` pixels.

    Colour channels (the first three) are interpolated bilinearly, the others (height) with
    nearest neighbour so heights stay physical and edges sharp. Uncovered pixels become 0.
    """
    image = np.asarray(image)
    shape = image.shape[-2:]
    pivot = np.array(shape, dtype=np.float64) / 2.0
    inv = _rotation(angle).T
    # output index o has centre o + 0.5; its source centre is R^T (o + 0.5 - pivot - t) + pivot
    offset = inv @ (0.5 - pivot - np.asarray(translation, dtype=np.float64)) + pivot - 0.5
    out = np.empty_like(image)
    for ch in range(image.shape[0]):
        order = 1 if ch < 3 else 0
        out[ch] = ndimage.affine_transform(
            image[ch], inv, offset=offset, order=order, mode="constant", cval=0.0, prefilter=False
        )
    return out


def _inside(pixel: tuple[int, int], shape: tuple[int, ...], margin: int) -> bool:
    return margin <= pixel[0] < shape[-2] - margin and margin <= pixel[1] < shape[-1] - margin


def se2_transform(
    sample: Mapping[str, Any],
    pick_transform: tuple[float, Sequence[float]],
    place_transform: tuple[float, Sequence[float]] | None = None,
    margin: int = 0,
) -> Sample | None:
    """Apply (angle, (drow, dcol)) transforms to the pick and place images and their labels.

    ``place_transform`` defaults to ``pick_transform`` (one workspace). Returns ``None`` when a
    label would leave the image (closer than ``margin`` pixels to its border).
    """
    same = place_transform is None
    place_transform = pick_transform if same else place_transform
    pick_img, place_img = _as_numpy(sample["pick_img"]), _as_numpy(sample["place_img"])
    a0, t0 = pick_transform
    a1, t1 = place_transform
    pick_px = transform_pixel(_as_numpy(sample["pick_px"]), a0, t0, pick_img.shape[-2:])
    place_px = transform_pixel(_as_numpy(sample["place_px"]), a1, t1, place_img.shape[-2:])
    if not (_inside(pick_px, pick_img.shape, margin) and _inside(place_px, place_img.shape, margin)):
        return None
    out = dict(sample)
    new_pick = warp_image(pick_img, a0, t0)
    out["pick_img"] = _like(new_pick, sample["pick_img"])
    out["place_img"] = out["pick_img"] if same else _like(warp_image(place_img, a1, t1), sample["place_img"])
    if "place_fine" in sample:
        # the place image at a finer resolution (an SE(3) head's): the same turn about the same centre,
        # the shift scaled to its pixels, so the model pixel's centre stays over the same point
        fine = _as_numpy(sample["place_fine"])
        q = fine.shape[-2] / place_img.shape[-2]
        out["place_fine"] = _like(warp_image(fine, a1, np.asarray(t1, dtype=np.float64) * q), sample["place_fine"])
    out["pick_px"] = _like(np.array(pick_px, dtype=np.int64), sample["pick_px"])
    out["place_px"] = _like(np.array(place_px, dtype=np.int64), sample["place_px"])
    if "pick_yaw" in sample:
        yaw = float(_as_numpy(sample["pick_yaw"])) + a0
        out["pick_yaw"] = _like(np.float32((yaw + math.pi) % (2 * math.pi) - math.pi), sample["pick_yaw"])
    if "place_yaw" in sample:
        out.update(_turn_place_rotation(sample, a0, a1))
    return out


def _turn_place_rotation(sample: Mapping[str, Any], a0: float, a1: float) -> Sample:
    """The place labels after the pick image turned by ``a0`` and the place image by ``a1``.

    The labels are the rotation R = R_place R_pick^-1 (``lovmm.data.episode``). The carried object
    now starts turned by ``a0`` and must end turned by ``a1``, so R becomes Rz(a1) R Rz(-a0). With
    no tilt that is the yaw plus a1 - a0; with a tilt, roll and pitch change too whenever a0 is not
    0 (keeping them, as a plain yaw shift does, turns the tilt's direction by -a0).
    """
    yaw = float(_as_numpy(sample["place_yaw"]))
    if "place_roll" not in sample or "place_pitch" not in sample:
        return {"place_yaw": _like(np.float32((yaw + a1 - a0) % (2 * math.pi)), sample["place_yaw"])}
    roll, pitch = float(_as_numpy(sample["place_roll"])), float(_as_numpy(sample["place_pitch"]))
    q = geometry.quat_from_euler(roll, pitch, yaw)
    q = geometry.quat_multiply(geometry.quat_multiply(geometry.quat_from_euler(0.0, 0.0, a1), q),
                               geometry.quat_from_euler(0.0, 0.0, -a0))
    r, p, y = geometry.euler_from_quat(q)
    return {
        "place_yaw": _like(np.float32(y % (2 * math.pi)), sample["place_yaw"]),
        "place_roll": _like(np.float32(r), sample["place_roll"]),
        "place_pitch": _like(np.float32(p), sample["place_pitch"]),
    }


@AUGMENTATIONS.register("se2")
class SE2Perturbation:
    """Random rotation and translation of the images, labels transformed along, out-of-image labels rejected."""

    def __init__(
        self,
        max_rotation: float = math.pi,
        translation_std: float = 0.15,
        margin: int = 2,
        max_tries: int = 20,
        p: float = 1.0,
    ) -> None:
        """``translation_std`` is a fraction of the shorter image side; angles in radians."""
        if max_rotation < 0 or translation_std < 0 or not 0 <= p <= 1 or max_tries < 1:
            raise ValueError(
                "se2 augmentation needs max_rotation >= 0, translation_std >= 0, 0 <= p <= 1, max_tries >= 1"
            )
        self.max_rotation = float(max_rotation)
        self.translation_std = float(translation_std)
        self.margin = int(margin)
        self.max_tries = int(max_tries)
        self.p = float(p)
        self.rejected = 0  # transforms drawn and rejected because a label left the image
        self.gave_up = 0  # samples left unchanged because every try was rejected

    def _draw(self, rng: np.random.Generator, shape: tuple[int, int]) -> tuple[float, np.ndarray]:
        angle = float(rng.uniform(-self.max_rotation, self.max_rotation))
        translation = rng.normal(0.0, self.translation_std * min(shape), size=2)
        return angle, translation

    def __call__(self, sample: Sample, rng: np.random.Generator) -> Sample:
        if self.p < 1 and rng.random() >= self.p:
            return sample
        same = same_workspace(sample)
        pick_shape = tuple(_as_numpy(sample["pick_img"]).shape[-2:])
        place_shape = tuple(_as_numpy(sample["place_img"]).shape[-2:])
        for _ in range(self.max_tries):
            pick_t = self._draw(rng, pick_shape)
            place_t = None if same else self._draw(rng, place_shape)
            out = se2_transform(sample, pick_t, place_t, margin=self.margin)
            if out is not None:
                return out
            self.rejected += 1
        self.gave_up += 1
        return sample


# --- photometric -----------------------------------------------------------------------------


@AUGMENTATIONS.register("photometric")
class PhotometricJitter:
    """Lighting, brightness, contrast, Gaussian noise and blur on the RGB channels; height untouched."""

    def __init__(
        self,
        brightness: float = 0.2,
        contrast: float = 0.2,
        lighting: float = 0.05,
        noise_std: float = 0.02,
        blur_prob: float = 0.3,
        blur_sigma: tuple[float, float] = (0.3, 1.2),
        p: float = 1.0,
    ) -> None:
        """Factors are relative: brightness 0.2 scales RGB by U(0.8, 1.2); lighting is a per-channel gain std."""
        if min(brightness, contrast, lighting, noise_std) < 0 or not 0 <= blur_prob <= 1 or not 0 <= p <= 1:
            raise ValueError("photometric augmentation needs non-negative factors and probabilities in [0, 1]")
        if len(blur_sigma) != 2 or not 0 <= blur_sigma[0] <= blur_sigma[1]:
            raise ValueError(f"blur_sigma must be (low, high) with 0 <= low <= high, got {blur_sigma!r}")
        self.brightness = float(brightness)
        self.contrast = float(contrast)
        self.lighting = float(lighting)
        self.noise_std = float(noise_std)
        self.blur_prob = float(blur_prob)
        self.blur_sigma = (float(blur_sigma[0]), float(blur_sigma[1]))
        self.p = float(p)

    def jitter(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A photometrically jittered copy of a (C, H, W) image whose first three channels are RGB."""
        out = np.array(image, dtype=np.float32, copy=True)
        rgb = out[:3]
        rgb *= np.float32(rng.uniform(1 - self.brightness, 1 + self.brightness))
        rgb *= rng.normal(1.0, self.lighting, size=(3, 1, 1)).astype(np.float32)
        mean = rgb.mean()
        rgb[:] = (rgb - mean) * np.float32(rng.uniform(1 - self.contrast, 1 + self.contrast)) + mean
        if rng.random() < self.blur_prob:
            sigma = float(rng.uniform(*self.blur_sigma))
            for ch in range(3):
                rgb[ch] = ndimage.gaussian_filter(rgb[ch], sigma=sigma, mode="nearest")
        if self.noise_std > 0:
            rgb += rng.normal(0.0, float(rng.uniform(0, self.noise_std)), size=rgb.shape).astype(np.float32)
        np.clip(rgb, 0.0, 1.0, out=rgb)
        return out

    def __call__(self, sample: Sample, rng: np.random.Generator) -> Sample:
        if self.p < 1 and rng.random() >= self.p:
            return sample
        same = same_workspace(sample)
        out = dict(sample)
        out["pick_img"] = _like(self.jitter(_as_numpy(sample["pick_img"]), rng), sample["pick_img"])
        if same:
            out["place_img"] = out["pick_img"]
        else:
            out["place_img"] = _like(self.jitter(_as_numpy(sample["place_img"]), rng), sample["place_img"])
        return out


# --- none and composition --------------------------------------------------------------------


@AUGMENTATIONS.register("none")
class NoAugmentation:
    """The sample unchanged (the no-augmentation ablation)."""

    def __call__(self, sample: Sample, rng: np.random.Generator) -> Sample:
        return sample


@AUGMENTATIONS.register("compose")
class Compose:
    """Several augmentations applied in order, each with the same generator."""

    def __init__(self, augmentations: Sequence[str | Mapping[str, Any]] = ()) -> None:
        """``augmentations``: names or ``{name: ..., **kwargs}`` mappings of registered augmentations."""
        self.augmentations: list[Callable[[Sample, np.random.Generator], Sample]] = [
            build_augmentation(spec) for spec in augmentations
        ]

    def __call__(self, sample: Sample, rng: np.random.Generator) -> Sample:
        for aug in self.augmentations:
            sample = aug(sample, rng)
        return sample


def build_augmentation(spec: AugmentationSpec) -> Callable[[Sample, np.random.Generator], Sample]:
    """An augmentation from a name, a ``{name: ...}`` mapping, a list of those, or ``None`` (none)."""
    if spec is None:
        return NoAugmentation()
    if isinstance(spec, (str, Mapping)):
        return AUGMENTATIONS.build(spec)
    if isinstance(spec, Sequence):
        specs = list(spec)
        return Compose(specs) if len(specs) != 1 else build_augmentation(specs[0])
    raise RegistryError(
        f"augmentations are given by a name, a mapping with 'name' or a list of those, not {type(spec).__name__}"
    )
