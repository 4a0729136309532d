"""Camera frames through a MediaPipe landmarker in video mode: the loop both trackers share.

``MediaPipeVideo(model_path, camera, make, error, what)`` checks the model file and the
imports (each failure one line, raised as the caller's ``error``), builds the landmarker
with ``make(vision, BaseOptions(model_asset_path=...))`` and opens the camera (an index or a
video file). ``frames(parse)`` yields ``(seconds since the first frame, parse(result))``
per frame: the capture's own timestamp when it has one, else the tick clock. The model
file is the user's: this machine downloads no models. ``model_and_camera`` reads the
``MODEL[@CAMERA]`` of both trackers' ``--source mediapipe:MODEL[@CAMERA]``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any


def model_and_camera(arg: str) -> tuple[str, int | str]:
    """``MODEL[@CAMERA]`` -> (model path, camera): a number is a camera index, anything else
    a video file or device path, nothing camera 0 (split at the first ``@``)."""
    model, _, camera = arg.partition("@")
    return model, int(camera) if camera.isdigit() else (camera or 0)


class MediaPipeVideo:
    def __init__(self, model_path: str, camera: int | str, make: Callable[[Any, Any], Any],
                 error: type[Exception], what: str):
        if not Path(model_path).is_file():
            raise error(f"mediapipe:{model_path}: no such model file (download {what} from MediaPipe's model "
                        "page and pass its path)")
        try:
            import cv2
            from mediapipe.tasks.python import BaseOptions, vision
        except ImportError as e:
            raise error(f"mediapipe: {e.name} is not installed (pip install 'sleevelink[hands]')") from None
        self.landmarker = make(vision, BaseOptions(model_asset_path=model_path))
        self.capture = cv2.VideoCapture(camera)
        self._cv2 = cv2

    def frames(self, parse: Callable[[Any], Any]) -> Iterator[tuple[float, Any]]:
        import mediapipe as mp

        cv2, t0 = self._cv2, None
        while True:
            ok, bgr = self.capture.read()
            if not ok:
                return
            t_ms = int(self.capture.get(cv2.CAP_PROP_POS_MSEC)) or int(cv2.getTickCount() / cv2.getTickFrequency() * 1000)
            t0 = t_ms if t0 is None else t0
            image = mp.Image(image_format=mp.ImageFormat.SRGB, data=cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
            yield (t_ms - t0) / 1000.0, parse(self.landmarker.detect_for_video(image, t_ms))
