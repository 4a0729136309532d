"""Fleet tools: MCAP recorder, replay, replay-based checks, rerun visualisation, benchmarks."""
