"""MP4 video in and out through the ffmpeg binary that imageio-ffmpeg ships (H.264, AV1 and HEVC decoders).

Frames are located by their presentation timestamps, as LeRobot's own decoders do: ffmpeg seeks to the keyframe
before the first wanted time, decodes up to the last one, and reports each frame's pts (``showinfo``, with
``-copyts`` so the times are the file's own); each wanted time takes the nearest decoded frame, which must lie
within ``tolerance_s``.
"""

from __future__ import annotations

import re
import subprocess
import tempfile

import numpy as np

from advdex_common.errors import InputError

LEROBOT_TOLERANCE_S = 1e-4  # LeRobotDataset's default tolerance between a frame's timestamp and the video's
SHOWINFO = re.compile(r"\bn:\s*\d+\s+pts:\s*-?\d+\s+pts_time:(\S+).*?\bs:(\d+)x(\d+)")
PIX_FMT, CRF, GOP = "yuv444p", 12, 2
ENCODER = ("-c:v", "libx264", "-pix_fmt", PIX_FMT, "-crf", str(CRF), "-g", str(GOP), "-preset", "medium")
ENCODER_INFO = {"video.codec": "h264", "video.pix_fmt": PIX_FMT, "video.g": GOP, "video.crf": CRF}  # info.json


def ffmpeg_exe() -> str:
    import imageio_ffmpeg

    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as err:  # a platform without imageio-ffmpeg's bundled binary and no IMAGEIO_FFMPEG_EXE
        raise InputError(f"videos need an ffmpeg binary: {' '.join(str(err).split())}") from None


def decode_frames(path: str, times: np.ndarray, tolerance_s: float = LEROBOT_TOLERANCE_S) -> np.ndarray:
    """The frames of the video at ``path`` shown at ``times`` (seconds, the file's own timeline): (N, H, W, 3) uint8
    RGB. InputError when the file cannot be decoded or a time has no frame within ``tolerance_s``."""
    times = np.asarray(times, np.float64)
    first, last = float(times.min()), float(times.max())
    # trim, unlike select, ends the filter graph after the window, so ffmpeg stops decoding there
    window = f"trim=start={first - tolerance_s:.9f}:end={last + tolerance_s:.9f}"
    command = [
        ffmpeg_exe(),
        "-nostdin",
        "-hide_banner",
        "-loglevel",
        "info",
        "-threads",
        "1",
        "-noaccurate_seek",
        "-ss",
        f"{max(0.0, first - 1.0):.9f}",
        "-copyts",
        "-i",
        path,
        "-vf",
        f"{window},showinfo",
        "-fps_mode",
        "passthrough",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-",
    ]
    try:
        done = subprocess.run(command, capture_output=True, check=False)
    except OSError as err:
        raise InputError(f"{path}: cannot run ffmpeg to decode it ({err})") from None
    log = done.stderr.decode(errors="replace")
    if done.returncode != 0:
        last_line = next((line for line in reversed(log.splitlines()) if line.strip()), "no message")
        raise InputError(f"{path}: ffmpeg cannot decode the video ({last_line.strip()})")
    shown = SHOWINFO.findall(log)
    if not shown:
        low, high = first - tolerance_s, last + tolerance_s
        raise InputError(f"{path}: the video has no frame between {low:.6f} s and {high:.6f} s")
    width, height = int(shown[0][1]), int(shown[0][2])
    pts = np.array([float(t) for t, _, _ in shown])
    frames = np.frombuffer(done.stdout, np.uint8)
    if frames.size != len(pts) * height * width * 3:
        raise InputError(f"{path}: ffmpeg gave {frames.size} bytes for {len(pts)} frames of {width}x{height}")
    frames = frames.reshape(len(pts), height, width, 3)
    nearest = np.abs(times[:, None] - pts[None, :]).argmin(axis=1)
    off = np.abs(pts[nearest] - times)
    if (off > tolerance_s).any():
        k = int(off.argmax())
        raise InputError(
            f"{path}: no frame at {times[k]:.6f} s (nearest at {pts[nearest[k]]:.6f} s, tolerance {tolerance_s} s)"
        )
    return frames[nearest]


class Mp4Writer:
    """An H.264 MP4 written frame batch by frame batch through one ffmpeg process, frame k at k / fps seconds.
    4:4:4 chroma and CRF 12 keep the codec error small and any frame size valid; GOP 2 (as LeRobot encodes)
    keeps seeking cheap."""

    def __init__(self, path: str, height: int, width: int, fps: float):
        self.path, self.frames = path, 0
        self._log = tempfile.TemporaryFile()  # a file, not a pipe: a chatty ffmpeg cannot block on it
        command = [
            ffmpeg_exe(),
            "-nostdin",
            "-hide_banner",
            "-loglevel",
            "error",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
            f"{width}x{height}",
            "-r",
            f"{fps}",
            "-i",
            "-",
            *ENCODER,
            "-threads",
            "1",
            "-movflags",
            "+faststart",
            path,
        ]
        self._process = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=self._log)

    def write(self, frames: np.ndarray) -> None:
        try:
            self._process.stdin.write(np.ascontiguousarray(frames, np.uint8).tobytes())
        except BrokenPipeError:
            self._failed()
        self.frames += len(frames)

    def close(self) -> None:
        self._process.stdin.close()
        if self._process.wait() != 0:
            self._failed()
        self._log.close()

    def _failed(self) -> None:
        self._process.kill()
        self._process.wait()
        self._log.seek(0)
        message = " ".join(self._log.read().decode(errors="replace").split())[-300:]
        raise InputError(f"{self.path}: ffmpeg could not encode the frames ({message or 'no message'})")
