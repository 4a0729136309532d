"""runtime/mediapipe_video.py's ``MODEL[@CAMERA]``: the one reading of both trackers' mediapipe source."""

import pytest

from runtime.mediapipe_video import model_and_camera


@pytest.mark.parametrize("arg,want", [
    ("hand.task@2", ("hand.task", 2)),                           # a number: a camera index
    ("hand.task@0", ("hand.task", 0)),
    ("/m/pose.task@/dev/video1", ("/m/pose.task", "/dev/video1")),  # a path stays a path
    ("pose.task@clip.mp4", ("pose.task", "clip.mp4")),
    ("pose.task", ("pose.task", 0)),                             # no camera: camera 0
    ("pose.task@", ("pose.task", 0)),
])
def test_model_and_camera(arg, want):
    got = model_and_camera(arg)
    assert got == want and type(got[1]) is type(want[1])


def test_both_trackers_read_their_source_through_it():
    """A missing model file is each tracker's own one-line error, named by the model part only."""
    from hand_tracking.agent import open_source as hand_source
    from hand_tracking.landmarks import LandmarkError
    from skeleton_tracking.agent import open_source as skeleton_source
    from skeleton_tracking.sources import SkeletonError

    with pytest.raises(LandmarkError, match=r"^mediapipe:/none/hand.task: no such model file"):
        hand_source("mediapipe:/none/hand.task@1", 30.0)
    with pytest.raises(SkeletonError, match=r"^mediapipe:/none/pose.task: no such model file"):
        skeleton_source("mediapipe:/none/pose.task@/dev/video0", 30.0)
