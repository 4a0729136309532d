"""Stream health stepped with plain blocks: gaps, drift, flat and saturated channels, lost and back."""

import numpy as np

from sleeve_edge.health import StreamHealth

FS = 200.0
MS = 1_000_000


def feed(h, x, t0=0, block=10, arrival_lag_ns=0, skip_after=None, skip_ns=0, fs=FS):
    """Blocks of x stamped at the sample clock (fs), optionally with a gap of skip_ns after sample skip_after."""
    t = t0
    for i in range(0, len(x), block):
        if skip_after is not None and i == skip_after:
            t += skip_ns
        h.step(t, x[i:i + block], t + arrival_lag_ns)
        t += int(round(block * 1e9 / fs))
    return t


def noise(n, ch=4, seed=0):
    return np.random.default_rng(seed).normal(0, 10, (n, ch)).round()


def test_a_clean_stream_is_healthy():
    h = StreamHealth(FS, 4)
    feed(h, noise(2000))
    assert h.reasons() == [] and h.status()["state"] == "ok"
    assert abs(h.status()["measured_rate_hz"] - FS) < 1


def test_a_gap_by_timestamp_is_counted_and_holds_decisions_back():
    h = StreamHealth(FS, 4)
    feed(h, noise(1000), skip_after=500, skip_ns=100 * MS)
    st = h.status()
    assert st["gaps"] == 1 and st["missing_samples"] == 20
    assert "gap" in h.reasons(2700 * MS)  # the gap ends at 2.6 s on the stream clock: just after it
    assert h.reasons() == []                                   # 2.4 s later: healthy again


def test_rate_drift_from_the_stamps():
    h = StreamHealth(FS, 4)
    feed(h, noise(2000), fs=180.0)  # a board declaring 200 Hz that runs at 180
    assert "rate_drift" in h.reasons() and abs(h.drift() + 0.1) < 0.01


def test_flat_and_saturated_channels_are_named():
    x = noise(400)
    x[:, 1] = 0.0                                    # an unplugged electrode
    x[200:, 2] = np.clip(x[200:, 2] * 40, -127, 127)  # the amplifier at its rail
    h = StreamHealth(FS, 4)
    feed(h, x)
    assert h.reasons() == ["flat_channel:1", "saturated_channel:2"]


def test_quantised_rest_is_not_saturation():
    # a quiet int8 channel repeats its small extremes often: only the range's top is a rail
    x = np.random.default_rng(1).integers(-2, 3, (400, 4)).astype(float)
    x[:50] = noise(50) * 10
    h = StreamHealth(FS, 4)
    feed(h, x)
    assert h.saturated == []


def test_lost_when_nothing_arrives_and_back_when_it_does():
    h = StreamHealth(FS, 4)
    t = feed(h, noise(400))
    last = h.last_arrival_ns
    assert not h.tick(last + 200 * MS) and not h.lost
    assert h.tick(last + 260 * MS) and h.lost and h.reasons() == ["stream_lost"]
    assert not h.tick(last + 300 * MS)  # declared once
    assert h.status()["lost_at_ns"] == last + 260 * MS
    assert h.step(t + 2000 * MS, noise(10), t + 2000 * MS)  # back
    st = h.status()
    assert st["lost"] == 1 and st["back"] == 1 and st["state"] != "lost" and st["gaps"] == 0


def test_samples_taken_before_the_loss_are_late_not_a_return():
    h = StreamHealth(FS, 4)
    t = feed(h, noise(400))
    lost_at = h.last_arrival_ns + 260 * MS
    assert h.tick(lost_at)
    # held in a stalled inlet: the block that follows the last one, arriving after the loss
    assert h.late(t, 10) and h.lost and h.status()["late_samples"] == 10
    assert not h.late(lost_at + 50 * MS, 10)  # taken after the loss was declared: a return
    assert h.step(lost_at + 50 * MS, noise(10), lost_at + 60 * MS) and not h.lost
    assert not h.late(t, 10)  # not lost: nothing is late
