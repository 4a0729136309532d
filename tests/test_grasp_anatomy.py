"""Seed 001's grasp on the simulated sleeve with forearm anatomy: the sleeve's calibration
reports each gesture's EMG levels, the interpreter's grasp finds the flexor and extensor
channels and the user's Ymin / Ymax from them, a fist starts the grasp, it holds while the
hand relaxes, and a wrist extension releases it."""

import numpy as np
import pytest

from interpreter.config import Channel, GraspConfig
from interpreter.grasp import GraspController, grasp_channels
from protocol.vocabulary import load_vocabulary
from sleeve_edge.calibration import calibrate
from sleeve_edge.filters import filter_offline
from sleeve_edge.settings import DEFAULTS
from sleeve_edge.sources.script import ScriptSegment
from sleeve_edge.sources.sim import EXTENSOR_GESTURE, Nuisances, SimSleeve

FS = 1000.0
FIST, REST = 1, 0
NAMES = load_vocabulary("biosleeve16").names  # the simulated sleeve's 16 gestures, in its order
NUISANCES = Nuisances()  # the defaults: as hard as the real recordings (see the last test)


def seg(gesture, seconds, force=0.7):
    return ScriptSegment(gesture, seconds, (force, force), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def record(sim, segments):
    sim.play(segments)
    emg, _, _ = sim.read(int(round(sum(s.duration_s for s in segments) * FS)))
    return emg


def calibration_report(sim) -> dict:
    """The sleeve's calibration of a rest, a held fist and a held wrist extension (3 s each,
    the first second of each dropped as the operator's reaction): its report, as published."""
    parts = []
    for g in (REST, FIST, EXTENSOR_GESTURE):
        parts.append((record(sim, [seg(g, 3.0)])[int(FS):], g))
        record(sim, [seg(REST, 1.0)])
    return calibrate(parts, FS, NAMES, DEFAULTS).report


@pytest.mark.parametrize("seed", range(5))
def test_fist_grasps_and_extension_releases(seed):
    sim = SimSleeve(16, FS, seed=seed, anatomy=True, nuisances=NUISANCES)
    cal = grasp_channels(calibration_report(sim)["emg_levels"], "rest", "fist", "wrist_extension")
    assert abs(cal["flexor"]["channel"] - sim.flexor_electrode) <= 1
    assert abs(cal["extensor"]["channel"] - sim.extensor_electrode) <= 1
    assert cal["flexor"]["max"] > 3 * cal["flexor"]["min"]

    grasp = GraspController(GraspConfig(target="gripper", flexor=Channel(**cal["flexor"]),
                                        extensor=Channel(**cal["extensor"])))
    trial = [seg(REST, 1.0), seg(FIST, 1.5), seg(REST, 2.0), seg(EXTENSOR_GESTURE, 1.0), seg(REST, 1.0)]
    emg = filter_offline(record(sim, trial), FS)
    out = grasp.feed(emg, FS, 0)
    t = np.array([t_ns for t_ns, _ in out]) / 1e9
    pos = np.array([p for _, p in out])
    assert pos[t < 1.0].max() == 0.0  # rest: open
    assert pos[(t > 1.8) & (t < 2.5)].min() > 0.5  # the fist closes the gripper
    assert pos[(t > 3.0) & (t < 4.5)].min() > 0.5  # and it holds while the hand relaxes
    assert pos[t > 5.5].max() == 0.0  # the wrist extension released it


def test_arm_follows_while_emg_grasps():
    """Seed 001's two loops at once: the IMU arm drives MM ee, the calibrated EMG the gripper."""
    from interpreter.config import load_config
    from interpreter.core import Interpreter
    from protocol.messages import EmgBlock
    from tests.interpreter.interp_stream import T0, commands, stream
    from tests.interpreter.interp_stream import seg as arm_seg

    sim = SimSleeve(16, FS, seed=7, anatomy=True, nuisances=NUISANCES)
    core = Interpreter(load_config())
    core.set_name = "arm1_grasp"
    core._enter_set()
    assert core.grasp is None and "no calibration report" in core.status()["grasp"]["sets"]["arm1_grasp"]["waiting"]
    core.calibrated({"model_id": "s1-m1", **calibration_report(sim)})  # the shipped set's channels: calibrated
    grasp = core.status()["grasp"]
    assert grasp["calibration"] == "s1-m1"
    assert abs(grasp["sets"]["arm1_grasp"]["flexor"]["channel"] - sim.flexor_electrode) <= 1
    phases = [(REST, "rest", 1000, -90.0), (FIST, "fist", 1500, -60.0), (REST, "rest", 2000, -30.0),
              (EXTENSOR_GESTURE, "wrist_extension", 1000, -30.0), (REST, "rest", 1000, -30.0)]
    emg = filter_offline(record(sim, [seg(g, ms / 1000) for g, _n, ms, _p in phases]), FS)
    arm = stream([arm_seg(name, ms, upper_arm=(0.0, pitch, 0.0)) for _g, name, ms, pitch in phases])
    blocks = [EmgBlock(t_ns=T0 + i * 1_000_000, fs=FS, samples=emg[i:i + 50].astype(np.float32))
              for i in range(0, len(emg), 50)]
    messages = sorted(arm + blocks, key=lambda m: m.t_ns)
    outs = []
    for m in messages:
        outs += core.step(m)
    cmds = commands(outs)
    ee = [c[3]["position"] for c in cmds if c[2] == "ee"]
    grip = [c[3]["closure"] for c in cmds if c[2] == "gripper"]
    assert len(ee) > 10 and np.ptp(np.array(ee)[:, 2]) > 0.05  # the arm followed the upper arm's lift
    assert max(grip) > 0.5 and grip[-1] == 0.0  # gripped on the fist, released on the extension
    i_max = int(np.argmax(grip))
    assert all(g > 0.5 for g in grip[i_max:i_max + 20])  # and held while the arm kept moving


@pytest.mark.slow
@pytest.mark.parametrize("anatomy", [False, True])
def test_the_default_simulated_sleeve_scores_about_the_real_recordings(anatomy):
    """The default pipeline gets 96 % held out on the real myo-readings; the simulated sleeve
    with its default nuisances must land within 2 points of it (seeded, so deterministic)."""
    from sleeve_edge.settings import Settings
    from sleeve_edge.sim_eval import held_out_accuracy

    accs = [held_out_accuracy(tuple(range(16)), Settings(), seed=s, anatomy=anatomy) for s in range(3)]
    assert abs(100 * np.mean(accs) - 96.0) <= 2.0
