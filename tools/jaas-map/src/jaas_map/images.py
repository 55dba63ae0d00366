"""Still images: PNG/JPEG bytes -> RGB arrays, and ``--image-size`` resizing."""

from __future__ import annotations

import io

import numpy as np

from advdex_common.errors import InputError


def decode_image(where: str, data: bytes | None) -> np.ndarray:
    """Encoded image bytes (PNG, JPEG, ... as Pillow reads them) -> (H, W, 3) uint8 RGB, exactly as stored."""
    from PIL import Image, UnidentifiedImageError

    if not data:
        raise InputError(f"{where}: no image bytes")
    try:
        with Image.open(io.BytesIO(data)) as image:
            return np.asarray(image.convert("RGB"))
    except (UnidentifiedImageError, OSError, ValueError) as err:
        raise InputError(f"{where}: not a decodable image ({' '.join(str(err).split())})") from None


def resize_images(images: np.ndarray, size: int) -> np.ndarray:
    """(T, H, W, 3) uint8 -> (T, size, size, 3) by Pillow's bilinear filter, which widens its support when it
    shrinks (antialiased, like the training loader's ``interpolate(..., antialias=True)``); the aspect ratio is
    not kept. Frames already of that size are returned as they are."""
    from PIL import Image

    if images.shape[1:3] == (size, size):
        return images
    resample = Image.Resampling.BILINEAR
    return np.stack([np.asarray(Image.fromarray(frame).resize((size, size), resample)) for frame in images])
