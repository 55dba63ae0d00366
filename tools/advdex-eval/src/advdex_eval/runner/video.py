"""Videos of trials: camera "main" rendered at its own resolution (for watching, larger than what the policy
sees), written as MP4 (H.264 through imageio-ffmpeg), or as GIF where no encoder is available, to a temporary
sibling that is renamed."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from advdex_common.files import write_atomic


class Camera:
    """Renders camera "main" of a TaskEnv at ``size`` pixels square, as the env renders it (its shadows setting,
    no reflections); follows the env's model when a reset recompiles it (the model's offscreen buffer is enlarged
    to fit). Rendering reads the state only."""

    def __init__(self, size: int):
        self.size, self.model, self.renderer = size, None, None

    def __call__(self, env) -> np.ndarray:
        if env.model is not self.model:
            from advdex_eval.sim.render import OffscreenRenderer

            self.close()
            self.renderer = OffscreenRenderer(env.model, self.size, bool(getattr(env, "shadows", False)))
            self.model = env.model
        self.renderer.update_scene(env.data, camera="main")
        return self.renderer.render()

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
        self.model, self.renderer = None, None


def mp4_available() -> bool:
    """Whether imageio-ffmpeg and its ffmpeg binary are there."""
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return False
    return True


def write_video(frames: list[np.ndarray], stem: Path, fps: float) -> Path:
    """Write ``frames`` ((H, W, 3) uint8) to ``stem`` + ``.mp4`` (or ``.gif``); returns the path written."""
    import imageio.v3 as iio

    if not frames:
        raise ValueError("no frames to write: the environment rendered no images")
    video = np.stack([np.asarray(f, np.uint8) for f in frames])
    # H.264's 4:2:0 chroma needs even sides
    video = np.pad(video, ((0, 0), (0, video.shape[1] % 2), (0, video.shape[2] % 2), (0, 0)), mode="edge")
    mp4 = mp4_available()
    target = stem.with_name(stem.name + (".mp4" if mp4 else ".gif"))

    def write(tmp: Path) -> None:
        if mp4:
            iio.imwrite(
                tmp,
                video,
                plugin="FFMPEG",
                fps=fps,
                codec="libx264",
                quality=7,
                macro_block_size=1,
                ffmpeg_log_level="error",
            )
        else:
            iio.imwrite(tmp, video, extension=".gif", duration=1000.0 / fps, loop=0)

    return write_atomic(target, write, keep_suffix=True)
