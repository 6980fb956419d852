"""Animated GIFs of rendered trials (``gripopt replay``).

Pillow writes the GIF: it is already installed as a dependency of matplotlib, and an
animated GIF is one call there.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence

import numpy as np
from PIL import Image

from gripopt.common.files import write_bytes_atomic


def gif_bytes(frames: Sequence[np.ndarray], frame_duration: float = 0.1) -> bytes:
    """Encode RGB frames, each (h, w, 3) uint8, as an endlessly looping GIF.

    Parameters
    ----------
    frames : sequence of (h, w, 3) uint8
    frame_duration : float, s
    """
    if not frames:
        raise ValueError("no frames to write")
    images = [Image.fromarray(np.asarray(frame, np.uint8)) for frame in frames]
    buffer = io.BytesIO()
    images[0].save(
        buffer,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=int(round(frame_duration * 1000)),
        loop=0,
    )
    return buffer.getvalue()


def write_gif(
    frames: Sequence[np.ndarray], path: str | os.PathLike, frame_duration: float = 0.1
) -> None:
    """Write frames as an animated GIF, atomically."""
    write_bytes_atomic(path, gif_bytes(frames, frame_duration))


def captioned(frame: np.ndarray, text: str) -> np.ndarray:
    """The frame with ``text`` on a white band along its top edge (a new array)."""
    from PIL import ImageDraw

    image = Image.fromarray(np.asarray(frame, np.uint8))
    draw = ImageDraw.Draw(image)
    band = 14
    draw.rectangle([0, 0, image.width, band], fill=(255, 255, 255))
    draw.text((4, 2), text, fill=(0, 0, 0))
    return np.asarray(image)


def png_bytes(frame: np.ndarray) -> bytes:
    """Encode one RGB frame, (h, w, 3) uint8, as PNG."""
    buffer = io.BytesIO()
    Image.fromarray(np.asarray(frame, np.uint8)).save(buffer, format="PNG")
    return buffer.getvalue()


def write_png_frames(frames: Sequence[np.ndarray], directory: str | os.PathLike) -> list[str]:
    """Write frames as ``frame_000.png`` ... into ``directory``; returns the file names."""
    names = []
    for i, frame in enumerate(frames):
        name = f"frame_{i:03d}.png"
        write_bytes_atomic(os.path.join(directory, name), png_bytes(frame))
        names.append(name)
    return names
