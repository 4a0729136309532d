"""The calibrated model on the edge host, stored so that loading it cannot run code.

A model is two files side by side: ``<name>.npz`` holds only numeric arrays
(read with ``allow_pickle=False``) and ``<name>.json`` holds the metadata: the
format version, the pipeline settings (window, step, features, filter, vote,
rejection), the sample rate and channel count it was trained for, the class
names, the classifier's scalar parameters and the calibration report.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import classifiers
from .force import ForceRange
from .settings import Settings

FORMAT = "sleevelink-edge-model"
FORMAT_VERSION = 1


class ModelError(ValueError):
    """A model file that is missing, unreadable, or of another format or version."""


def default_dir() -> Path:
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "sleevelink" / "models"


@dataclass
class EdgeModel:
    settings: Settings
    fs: float
    n_channels: int
    class_names: tuple[str, ...]   # index -> name, for the labels the classifier returns
    classifier: classifiers.Classifier
    force: ForceRange
    model_id: str = ""
    report: dict[str, Any] = field(default_factory=dict)

    def meta(self) -> dict[str, Any]:
        _arrays, clf_meta = self.classifier.to_arrays()
        return {
            "format": FORMAT, "version": FORMAT_VERSION, "model_id": self.model_id,
            "settings": self.settings.to_dict(), "fs": self.fs, "n_channels": self.n_channels,
            "class_names": list(self.class_names), "classifier": self.classifier.name,
            "classifier_params": clf_meta, "report": self.report,
        }


def new_model_id(sleeve_id: str) -> str:
    return f"{sleeve_id}-{time.strftime('%Y%m%dT%H%M%S', time.gmtime())}"


def save(model: EdgeModel, path: Path) -> Path:
    """Write <path>.npz and <path>.json (path without suffix); returns the .json path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays, _ = model.classifier.to_arrays()
    out = {f"clf.{k}": np.asarray(v) for k, v in arrays.items()}
    out.update({"force.classes": model.force.classes, "force.rho_min": model.force.rho_min,
                "force.rho_max": model.force.rho_max})
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **out)
    os.replace(tmp, path.with_suffix(".npz"))
    meta = path.with_suffix(".json")
    meta.write_text(json.dumps(model.meta(), indent=2, default=_jsonable))
    return meta


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(f"{type(v).__name__} is not JSON")


def load(path: Path) -> EdgeModel:
    path = Path(path)
    meta_path, npz_path = path.with_suffix(".json"), path.with_suffix(".npz")
    try:
        meta = json.loads(meta_path.read_text())
    except OSError as e:
        raise ModelError(f"{meta_path}: cannot read ({e.strerror})") from None
    except json.JSONDecodeError as e:
        raise ModelError(f"{meta_path}: not JSON (line {e.lineno}: {e.msg})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ModelError(f"{meta_path}: not a {FORMAT} file")
    if meta.get("version") != FORMAT_VERSION:
        raise ModelError(f"{meta_path}: version {meta.get('version')!r}, this build reads {FORMAT_VERSION}")
    try:
        with np.load(npz_path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as e:
        raise ModelError(f"{npz_path}: cannot read arrays ({e})") from None
    try:
        clf = classifiers.load(meta["classifier"], {k[4:]: v for k, v in arrays.items() if k.startswith("clf.")},
                               meta["classifier_params"])
        force = ForceRange(arrays["force.classes"], arrays["force.rho_min"], arrays["force.rho_max"])
        return EdgeModel(Settings.from_dict(meta["settings"]), float(meta["fs"]), int(meta["n_channels"]),
                         tuple(meta["class_names"]), clf, force, meta.get("model_id", ""), meta.get("report", {}))
    except (KeyError, TypeError, ValueError) as e:
        raise ModelError(f"{meta_path}: incomplete model ({type(e).__name__}: {e})") from None
