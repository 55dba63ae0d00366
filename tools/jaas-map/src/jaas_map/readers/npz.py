"""Loading ``.npz`` inputs safely and checking their arrays, with one-line errors naming file, key and shapes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from advdex_common.errors import InputError
from advdex_common.loaders import load_npz
from advdex_common.store.origin import SimOrigin

TWO_PI = 2 * np.pi


class NpzInput:
    """The arrays of one ``.npz`` file, loaded without pickle (``advdex_common.loaders.load_npz``)."""

    def __init__(self, path: str | Path):
        self.path = str(path)
        self.arrays = load_npz(path)

    def has(self, key: str) -> bool:
        return key in self.arrays

    def first(self, *keys: str) -> str | None:
        """The first of ``keys`` present in the file."""
        return next((k for k in keys if k in self.arrays), None)

    def require(self, what: str, *aliases: str) -> np.ndarray:
        key = self.first(*aliases)
        if key is None:
            raise InputError(
                f"{self.path}: missing {what} (accepted keys: {', '.join(aliases)}); "
                f"found keys: {', '.join(sorted(self.arrays)) or 'none'}"
            )
        value = self.arrays[key]
        if value.ndim == 0:
            raise InputError(f"{self.path}: {key!r} is a single value (shape ()), expected one row per frame")
        return value

    def text(self, key: str) -> str | None:
        if key not in self.arrays:
            return None
        value = self.arrays[key]
        if value.dtype.kind not in "US" or value.size != 1:
            raise InputError(f"{self.path}: {key!r} must be one string, got dtype {value.dtype} shape {value.shape}")
        return str(value.reshape(()).item())

    def number(self, key: str) -> float | None:
        if key not in self.arrays:
            return None
        value = self.arrays[key]
        if value.size != 1 or value.dtype.kind not in "iuf":
            raise InputError(f"{self.path}: {key!r} must be one number, got dtype {value.dtype} shape {value.shape}")
        return float(value.reshape(()).item())


def check_array(
    path: str,
    key: str,
    value: np.ndarray,
    trailing: tuple[int, ...],
    frames: int | None = None,
    *,
    angles: bool = False,
) -> np.ndarray:
    """A float64 copy of a (T, *trailing) numeric array that is finite, of the right shape, and in radians."""
    if value.dtype.kind not in "iuf":
        raise InputError(f"{path}: {key!r} must be numeric, got dtype {value.dtype}")
    if value.ndim != 1 + len(trailing) or value.shape[1:] != trailing:
        want = ", ".join(["T", *map(str, trailing)])
        raise InputError(f"{path}: {key!r} has shape {value.shape}, expected ({want})")
    if frames is not None and value.shape[0] != frames:
        raise InputError(f"{path}: {key!r} has {value.shape[0]} frames, expected {frames} like the other arrays")
    if len(value) == 0:
        raise InputError(f"{path}: {key!r} is empty: the episode has no frames")
    value = value.astype(np.float64)
    finite = np.isfinite(value).reshape(len(value), -1).all(axis=1)
    if not finite.all():
        raise InputError(f"{path}: {key!r} has NaN or Inf at frame {int(np.argmin(finite))}")
    if angles and value.size and np.abs(value).max() > TWO_PI:
        frame = int(np.argmax(np.abs(value).reshape(len(value), -1).max(axis=1) > TWO_PI))
        raise InputError(
            f"{path}: {key!r} has |value| {np.abs(value).max():.1f} > 2*pi at frame {frame}: "
            "angles look like degrees, expected radians"
        )
    return value


def check_flags(path: str, key: str, value, frames: int) -> np.ndarray:
    """(T,) bool from per-frame flags given as bool or 0/1 (a list or an array)."""
    value = np.asarray(value)
    if value.shape != (frames,):
        raise InputError(f"{path}: {key!r} has shape {value.shape}, expected ({frames},): one flag per frame")
    if value.dtype != np.bool_ and not (value.dtype.kind in "iuf" and np.isin(value, (0, 1)).all()):
        raise InputError(f"{path}: {key!r} must be bool (or 0/1), got dtype {value.dtype}")
    return value.astype(bool)


SIM_ORIGIN_KEYS = ("task", "variant", "region", "episode_seed")  # what advdex-eval demos writes of its reset


def sim_origin(npz: NpzInput) -> str | None:
    """``advdex-eval:task=T,variant=V,region=R,seed=S``: the simulated initial state of a demonstration that
    ``advdex-eval demos`` recorded (``advdex-eval replay`` resets to it); None for other files."""
    if not all(npz.has(key) for key in SIM_ORIGIN_KEYS):
        return None
    npz.number("episode_seed")  # checks it is one number
    seed = int(npz.arrays["episode_seed"].reshape(()).item())  # exactly (through a float, seeds past 2**53 round)
    return str(SimOrigin(npz.text("task"), npz.text("variant"), int(npz.number("region")), seed))


def read_streams(npz: NpzInput, frames: int) -> dict:
    """The optional keys every native ``.npz`` may carry: images, tactile, object points and pose, per-frame
    validity, text (instruction, task, domain) and fps."""
    path = npz.path
    out: dict = {
        "instruction": npz.text("instruction"),
        "task": npz.text("task"),
        "fps": npz.number("fps"),
        "domain": npz.text("domain"),
        "origin": sim_origin(npz),
    }
    if out["domain"] is not None and not out["domain"].strip():
        raise InputError(f"{path}: 'domain' is empty, expected a label such as 'human_glove' or 'dexh13'")
    if npz.has("valid"):
        out["valid"] = check_flags(path, "valid", npz.arrays["valid"], frames)
    if npz.has("images"):
        images = npz.arrays["images"]
        if images.dtype != np.uint8:
            raise InputError(f"{path}: 'images' must be uint8 (0-255), got dtype {images.dtype}")
        if images.ndim != 4 or images.shape[-1] != 3:
            raise InputError(f"{path}: 'images' has shape {images.shape}, expected (T, H, W, 3) RGB")
        if len(images) != frames:
            raise InputError(f"{path}: 'images' has {len(images)} frames, expected {frames} like the other arrays")
        out["image"] = images
    if npz.has("tactile"):
        tactile = npz.arrays["tactile"]
        tactile = tactile.reshape(len(tactile), -1) if tactile.ndim > 2 else tactile
        if tactile.ndim != 2:
            raise InputError(f"{path}: 'tactile' has shape {tactile.shape}, expected (T, K)")
        out["tactile"] = check_array(path, "tactile", tactile, tactile.shape[1:], frames).astype(np.float32)
    if npz.has("object_points"):
        points = npz.arrays["object_points"]
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise InputError(f"{path}: 'object_points' has shape {points.shape}, expected (P, 3) with P > 0")
        out["object_points"] = check_array(path, "object_points", points, (3,)).astype(np.float32)
    if npz.has("object_pose"):
        pose = check_array(path, "object_pose", npz.arrays["object_pose"], (7,), frames)
        norms = np.linalg.norm(pose[:, 3:], axis=1)
        bad = np.abs(norms - 1) > 1e-2
        if bad.any():
            k = int(np.argmax(bad))
            raise InputError(
                f"{path}: 'object_pose' quaternion at frame {k} has norm {norms[k]:.4f}, expected unit norm "
                "(layout: position xyz then quaternion w, x, y, z)"
            )
        pose[:, 3:] /= norms[:, None]
        out["object_pose"] = pose.astype(np.float32)
    return out
