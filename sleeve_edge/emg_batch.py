"""EMG blocks joined for the wire: one message per ``every`` blocks, no sample dropped.

A sleeve steps its pipeline on short blocks (5 ms) so a decision leaves as
soon as its window ends; the raw EMG it publishes beside the decisions is
telemetry (recorder, viewers, LSL), for which 200 messages a second cost
every receiver more than the samples do. ``add`` returns the blocks to send:
none while a batch fills, one joined block when it is full, and the batch so
far first when the new block does not follow it on the sample clock (a gap,
a stream back after a loss, another rate): joined samples are always
contiguous; ``flush`` sends what is pending when the stream ends. The joined
block carries the first block's time and the last block's label. ``every`` 1 sends each block as it is, 0 sends nothing.
"""

from __future__ import annotations

import numpy as np

from protocol.messages import EmgBlock

EMG_EVERY = 5  # 25 ms of 5 ms blocks per message


class EmgBatch:
    def __init__(self, every: int = EMG_EVERY):
        if every < 0:
            raise ValueError(f"--emg-every: {every} must be >= 0")
        self.every = every
        self.pending: list[EmgBlock] = []
        self.next_t_ns: int | None = None

    def add(self, block: EmgBlock) -> list[EmgBlock]:
        if self.every == 0:
            return []
        out = []
        if self.pending and (block.fs != self.pending[0].fs
                             or abs(block.t_ns - self.next_t_ns) > 0.5e9 / block.fs):  # not the next sample
            out.append(self._joined())
        self.pending.append(block)
        self.next_t_ns = block.t_ns + int(round(len(block.samples) * 1e9 / block.fs))
        if len(self.pending) >= self.every:
            out.append(self._joined())
        return out

    def flush(self) -> list[EmgBlock]:
        """What is still pending, joined (the stream ended or the agent stops)."""
        return [self._joined()] if self.pending else []

    def _joined(self) -> EmgBlock:
        blocks, self.pending = self.pending, []
        if len(blocks) == 1:
            return blocks[0]
        first = blocks[0]
        return EmgBlock(t_ns=first.t_ns, fs=first.fs, label=blocks[-1].label,
                        samples=np.concatenate([b.samples for b in blocks]))
