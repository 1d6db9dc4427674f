import numpy as np

from poolcap.runs import true_runs


def test_runs_of_true_with_exclusive_ends_at_both_edges_and_none():
    assert true_runs(np.array([1, 1, 0, 0, 1, 0, 1, 1, 1], bool)) == [(0, 2), (4, 5), (6, 9)]
    assert true_runs(np.zeros(5, bool)) == []
    assert true_runs(np.ones(3, bool)) == [(0, 3)]
    assert true_runs(np.zeros(0, bool)) == []
