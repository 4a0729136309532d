"""The field's offline metrics on plain inputs (LibEMG's documented example: null class 2)."""

import numpy as np
import pytest

from sleeve_edge.metrics import offline_metrics

Y = np.array([0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 2, 3, 3, 3, 3, 3, 3])
P = np.array([1, 0, 0, 0, 0, 2, 1, 1, 1, 1, 1, 1, 1, 2, 3, 3, 3, 3, 1, 1, 2, 3, 3, 3])
NAMES = ("open", "close", "rest", "test")


def test_metrics_of_the_documented_example():
    rej = np.zeros(len(Y), bool)
    rej[[5, 20]] = True  # the two decisions that went to rest by rejection
    m = offline_metrics([(Y, P, rej)], NAMES, rest=2)
    assert m["accuracy"] == pytest.approx(14 / 24)
    # wrong and not rest: the first (1 for 0), 12 (1 for 2), 14-17 (3 for 2), 18-19 (1 for 3)
    assert m["active_error_rate"] == pytest.approx(8 / 24)
    assert m["instability"] == pytest.approx(int((np.diff(P) != 0).sum()) / 24)
    assert m["rejection_rate"] == pytest.approx(2 / 24)
    tp, fp, fn = 4, 0, 2  # class 0 "open"
    assert m["f1_per_class"]["open"] == pytest.approx(2 * tp / (2 * tp + fp + fn))


def test_instability_counts_changes_within_each_part_only():
    a = (np.zeros(4, int), np.zeros(4, int), np.zeros(4, bool))
    b = (np.ones(4, int), np.ones(4, int), np.zeros(4, bool))
    m = offline_metrics([a, b], ("rest", "fist"))
    assert m["instability"] == 0.0 and m["accuracy"] == 1.0 and m["f1_per_class"] == {"rest": 1.0, "fist": 1.0}
