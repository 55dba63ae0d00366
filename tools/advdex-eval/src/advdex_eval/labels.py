"""MANO labels degraded like hand poses estimated from video (``advdex-eval demos --labels video``).

Three effects of a video pose estimator, seeded per episode (docs/advdex-eval.md, "Demonstrations"):

- temporally correlated noise: a stationary AR(1) process per number, x_t = rho x_{t-1} + sqrt(1 - rho^2) sd e_t
  with rho = exp(-dt / correlation_s), so the error drifts smoothly (a jitter-free but biased estimate over a few
  frames) instead of flickering; on ``transl`` in metres, and as small rotations composed onto
  ``global_orient`` and onto each of the 15 ``hand_pose`` joints (left-multiplied: R' = exp(noise) R);
- dropped frames: bursts of 1..``max_burst`` frames (the hand occluded or not detected), started with
  ``drop_rate`` per frame; they are marked invalid (``valid`` False) and hold the last valid (noisy) value, so
  every number stays finite; the first frame is always valid;
- camera poses varied per episode: not here, but TaskEnv's ``camera_jitter`` (``camera_position_sd_m``,
  ``camera_angle_sd_deg``), which moves the rendering camera.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class VideoNoise:
    """Standard deviations per number (stationary), the correlation time and the dropouts."""

    transl_sd_m: float = 0.003  # per axis: about 5 mm RMS in 3D
    orient_sd_deg: float = 2.0  # per rotation-vector axis of the wrist: about 3.5 degrees RMS
    pose_sd_deg: float = 3.0  # per axis of every finger joint: about 5 degrees RMS
    correlation_s: float = 0.3  # AR(1) time constant
    drop_rate: float = 0.03  # chance per frame that a dropout burst starts
    max_burst: int = 4  # frames; a burst is 1..max_burst long
    camera_position_sd_m: float = 0.03  # TaskEnv camera_jitter
    camera_angle_sd_deg: float = 3.0

    @property
    def camera_jitter(self) -> tuple[float, float]:
        return self.camera_position_sd_m, self.camera_angle_sd_deg


VIDEO_NOISE = VideoNoise()


def ar1(rng: np.random.Generator, frames: int, width: int, sd: float, rho: float) -> np.ndarray:
    """(frames, width) stationary AR(1) noise with standard deviation ``sd`` and lag-1 correlation ``rho``."""
    out = np.empty((frames, width))
    shocks = rng.normal(0.0, sd, (frames, width))
    out[0] = shocks[0]
    scale = np.sqrt(1.0 - rho * rho)
    for t in range(1, frames):
        out[t] = rho * out[t - 1] + scale * shocks[t]
    return out


def dropped(rng: np.random.Generator, frames: int, rate: float, max_burst: int) -> np.ndarray:
    """(frames,) bool validity: bursts of 1..max_burst invalid frames, each starting with ``rate``; frame 0 valid."""
    valid = np.ones(frames, bool)
    starts = rng.random(frames) < rate
    lengths = rng.integers(1, max_burst + 1, frames)
    for t in np.flatnonzero(starts[1:]) + 1:
        valid[t : t + lengths[t]] = False
    return valid


def _rotate(rotvecs: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """Axis-angles (..., 3) with the rotations ``noise`` (..., 3) composed on the left."""
    shape = rotvecs.shape
    noisy = Rotation.from_rotvec(noise.reshape(-1, 3)) * Rotation.from_rotvec(rotvecs.reshape(-1, 3))
    return noisy.as_rotvec().reshape(shape)


def video_labels(
    transl: np.ndarray,
    global_orient: np.ndarray,
    hand_pose: np.ndarray,
    fps: float,
    rng: np.random.Generator,
    noise: VideoNoise = VIDEO_NOISE,
) -> dict[str, np.ndarray]:
    """Exact MANO labels ((T, 3), (T, 3), (T, 45)) -> degraded ``transl``, ``global_orient``, ``hand_pose`` and
    ``valid`` (T,) bool."""
    frames = len(transl)
    rho = float(np.exp(-1.0 / (fps * noise.correlation_s)))
    out = {
        "transl": transl + ar1(rng, frames, 3, noise.transl_sd_m, rho),
        "global_orient": _rotate(global_orient, ar1(rng, frames, 3, np.radians(noise.orient_sd_deg), rho)),
        "hand_pose": _rotate(hand_pose, ar1(rng, frames, 45, np.radians(noise.pose_sd_deg), rho)),
    }
    valid = dropped(rng, frames, noise.drop_rate, noise.max_burst)
    last_valid = np.maximum.accumulate(np.where(valid, np.arange(frames), 0))
    out = {key: value[last_valid] for key, value in out.items()}
    out["valid"] = valid
    return out
