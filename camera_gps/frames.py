"""Where the camera process's frames come from: a frame source, and how one is named.

A source gives the empty-floor frame once (`empty`) and then a grayscale frame per Tc
(`frame`, None when there is none). `--frames` names it:

    device:N            a camera, OpenCV's VideoCapture index N
    video:PATH          a video file
    image:PATH          a still image (.png, .jpg, … or a .npy array), every frame the same;
                        a bare PATH ending .png, .jpg, .jpeg, .bmp, .tif, .tiff or .npy too
    MODULE:FACTORY      `FACTORY(config, camera, bus)` from an importable module: how the
                        simulation's rendered camera (`sim.frames:rendered`) is plugged in

The process knows sources only by this protocol; a source that also knows where each robot
truly is (`Truthful`: a simulation) lets the process check every pose's identity.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from base.bus import Bus
    from base.camera import Camera
    from base.launchfile import LaunchConfig


class FrameSource(Protocol):
    def empty(self) -> np.ndarray: ...

    def frame(self) -> np.ndarray | None: ...


@runtime_checkable
class Truthful(Protocol):
    def nearest(self, x: float, y: float) -> str | None:
        """The robot truly nearest the floor point (x, y), or None before any is known."""
        ...


class Captured:
    """Frames from a real camera or a video file, in grayscale."""

    def __init__(self, source: int | str) -> None:
        import cv2

        self.capture = cv2.VideoCapture(source)
        if not self.capture.isOpened():
            raise SystemExit(f"camera: cannot open {source!r}")

    def frame(self) -> np.ndarray | None:
        ok, image = self.capture.read()
        if not ok or image is None:
            return None
        return grayscale(image)

    def empty(self) -> np.ndarray:
        image = self.frame()
        if image is None:
            raise SystemExit("camera: no first frame for the empty floor")
        return image


def grayscale(image: np.ndarray) -> np.ndarray | None:
    """A frame as the pipeline takes it: one channel, 8 bits; None for what is no picture
    (not 2-D with 1, 3 or 4 channels, empty, or no numbers): a missing frame."""
    import cv2

    if not isinstance(image, np.ndarray) or image.size == 0 or image.dtype.kind not in "uifb":
        return None
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    elif image.ndim == 3 and image.shape[2] in (3, 4):  # BGR, BGRA: OpenCV's weights
        if image.dtype not in (np.uint8, np.uint16, np.float32):
            image = image.astype(np.float32)
        code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        image = cv2.cvtColor(image, code)
    if image.ndim != 2:
        return None
    if image.dtype != np.uint8:  # 16-bit sensors, floats: to 8 bits, as the pipeline expects
        values = np.nan_to_num(image.astype(np.float64), nan=0.0, posinf=0.0, neginf=0.0)
        top = float(values.max())
        image = cv2.convertScaleAbs(values, alpha=255.0 / max(1.0, top))
    return image


IMAGES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".npy")


class Still:
    """One image file as the camera's every frame: an empty floor photographed or rendered."""

    def __init__(self, path: str) -> None:
        import os

        import cv2

        if not os.path.isfile(path):
            raise SystemExit(f"camera: cannot read the image {path!r}: no such file")
        try:
            if path.lower().endswith(".npy"):
                image = np.load(path)
            else:  # in gray, 16-bit kept as such
                image = cv2.imread(path, cv2.IMREAD_GRAYSCALE | cv2.IMREAD_ANYDEPTH)
        except (OSError, ValueError) as error:
            raise SystemExit(f"camera: cannot read the image {path!r}: {error}") from None
        if not isinstance(image, np.ndarray) or image.ndim not in (2, 3) or image.size == 0:
            raise SystemExit(f"camera: cannot read the image {path!r}")
        if image.dtype.kind not in "ui":  # floats, booleans
            image = np.clip(image.astype(np.float64), 0, 255).astype(np.uint8)
        gray = grayscale(image)
        if gray is None:
            raise SystemExit(f"camera: {path!r} is no picture (shape {image.shape})")
        self.image = gray

    def frame(self) -> np.ndarray | None:
        return self.image.copy()

    def empty(self) -> np.ndarray:
        return self.image.copy()


Factory = Callable[["LaunchConfig", "Camera", "Bus"], FrameSource]


def open_source(spec: str, config: LaunchConfig, camera: Camera, bus: Bus) -> FrameSource:
    """The source `spec` names (see the module's text); a bad name is a one-line exit."""
    if spec.lower().endswith(IMAGES) and not spec.startswith(("image:", "video:")):
        return Still(spec)
    kind, sep, rest = spec.partition(":")
    if not sep or not rest:
        raise SystemExit(
            f"camera: --frames {spec!r}: expected device:N, video:PATH or MODULE:FACTORY"
            " (or image:PATH)"
        )
    if kind == "device":
        if not rest.isdigit():
            raise SystemExit(f"camera: --frames {spec!r}: a device is a VideoCapture index")
        return Captured(int(rest))
    if kind == "video":
        return Captured(rest)
    if kind == "image":
        return Still(rest)
    try:
        factory: Factory = getattr(importlib.import_module(kind), rest)
    except (ImportError, AttributeError) as error:
        raise SystemExit(f"camera: --frames {spec!r}: {error}") from None
    return factory(config, camera, bus)


def configured(config: LaunchConfig) -> str:
    """The launch file's real camera as a `--frames` name (`[camera_gps] source`)."""
    source = config.camera_gps.source
    return f"device:{source}" if isinstance(source, int) else f"video:{source}"
