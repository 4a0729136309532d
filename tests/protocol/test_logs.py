import logging

from runtime.logs import RateLimitedLog


def test_repeated_errors_are_rate_limited(caplog):
    log = RateLimitedLog(logging.getLogger("t"), period_s=60)
    with caplog.at_level(logging.WARNING):
        assert log.warning("k", "first") is True
        assert all(log.warning("k", "again") is False for _ in range(100))
        assert log.warning("other", "different key") is True
    assert [r.getMessage() for r in caplog.records] == ["first", "different key"]


def test_held_back_count_is_reported(caplog):
    log = RateLimitedLog(logging.getLogger("t"), period_s=0.0)
    log._last["k"] = 0.0
    log._held["k"] = 7
    with caplog.at_level(logging.WARNING):
        log.warning("k", "bad payload")
    assert caplog.records[-1].getMessage() == "bad payload (7 more like this held back)"
