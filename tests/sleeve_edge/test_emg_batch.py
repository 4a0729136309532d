"""EMG batching stepped with plain blocks: joined, contiguous, nothing dropped."""

import numpy as np
import pytest

from protocol.messages import EmgBlock
from sleeve_edge.emg_batch import EmgBatch

MS = 1_000_000


def block(t_ms, n=5, label=0, fs=1000.0, start=0):
    return EmgBlock(t_ns=int(t_ms * MS), fs=fs, label=label,
                    samples=np.arange(start, start + n * 2, dtype=np.float32).reshape(n, 2))


def test_five_blocks_become_one_with_every_sample_in_order():
    b = EmgBatch(5)
    outs = [b.add(block(5 * i, label=i, start=10 * i)) for i in range(10)]
    assert [len(o) for o in outs] == [0, 0, 0, 0, 1] * 2
    first, second = outs[4][0], outs[9][0]
    assert first.t_ns == 0 and second.t_ns == 25 * MS and first.label == 4 and second.label == 9
    assert first.samples.shape == (25, 2) and np.array_equal(first.samples.ravel(), np.arange(50))


def test_a_gap_sends_the_batch_so_far_first():
    b = EmgBatch(5)
    assert b.add(block(0)) == [] and b.add(block(5)) == []
    out = b.add(block(40))  # 30 ms missing on the sample clock
    assert len(out) == 1 and out[0].t_ns == 0 and out[0].samples.shape == (10, 2)
    assert b.pending[0].t_ns == 40 * MS


def test_flush_sends_what_is_pending_once():
    b = EmgBatch(5)
    b.add(block(0))
    b.add(block(5))
    out = b.flush()
    assert len(out) == 1 and out[0].samples.shape == (10, 2) and b.flush() == []


def test_one_sends_each_block_and_zero_sends_nothing():
    one, off = EmgBatch(1), EmgBatch(0)
    blk = block(0)
    assert one.add(blk) == [blk] and off.add(blk) == []
    with pytest.raises(ValueError, match="--emg-every: -1 must be >= 0"):
        EmgBatch(-1)
