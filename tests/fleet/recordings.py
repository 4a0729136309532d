"""Recordings written offline by the recorder core, with chosen receive times."""

from __future__ import annotations

from pathlib import Path

from fleet.recorder import Recorder, RecorderConfig


def write_recording(out_dir: Path, samples: list[tuple[str, bytes, int]], namespace: str) -> str:
    """samples: (key, payload, receive time ns) in receive order -> the .mcap path."""
    rec = Recorder(RecorderConfig(out_dir=str(out_dir), rec_id="offline", namespace=namespace, fsync=False))
    rec.start([("recorder", {"id": "offline", "namespace": namespace})])
    for key, data, t in samples:
        rec.on_sample(key, data, t)
    rec.finish()
    assert not rec.error, rec.error
    [path] = rec.files
    return path
