"""Dynamic time warping between two sequences of pose samples (DeepMimic's
DynamicTimeWarper; docs/deepmimic-reference.md §11).

D is (N+1)×(M+1) with D[0, 0] = 0 and the rest of row and column 0 infinite;
D[i, j] = c(a_{i−1}, b_{j−1}) + min(D[i−1, j−1], D[i−1, j], D[i, j−1]); the cost is D[N, M]
(not divided by the length). c = mean over entries of the Euclidean distance.

A line of cells at a time: along a row, with u_j = c_j + min(D[i−1, j−1], D[i−1, j]), the
recursion D[i, j] = min(u_j, c_j + D[i, j−1]) is solved by D[i, j] = S_j + min_{k<=j}(u_k − S_k),
S the running sum of the costs c — a cumulative minimum (columns alike).
"""

import numpy as np

_ROWS_PER_BLOCK = 64  # bounds the temporary (rows × M × J × D) array of the cost matrix


def frame_costs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cost of aligned frames: (N, J, D) and (N, J, D) -> (N,)."""
    return np.linalg.norm(a - b, axis=-1).mean(axis=-1)


def cost_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) frame costs of every pair of frames of (N, J, D) and (M, J, D)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    out = np.empty((len(a), len(b)))
    for start in range(0, len(a), _ROWS_PER_BLOCK):
        block = a[start : start + _ROWS_PER_BLOCK, None] - b[None]
        out[start : start + len(block)] = np.linalg.norm(block, axis=-1).mean(axis=-1)
    return out


def _scan(cost: np.ndarray, before: np.ndarray) -> np.ndarray:
    """Cells of one line given its costs and, per cell, the best of its two predecessors
    outside the line: D_j = min(cost_j + before_j, cost_j + D_{j−1}), D_{−1} = ∞."""
    s = np.cumsum(cost)
    return s + np.minimum.accumulate(cost + before - s)


def dtw_cost(a: np.ndarray, b: np.ndarray) -> float:
    """DTW cost between sample sequences (N, J, D) and (M, J, D); N, M >= 1."""
    c = cost_matrix(a, b)
    n, m = c.shape
    if n == 0 or m == 0:
        raise ValueError("dtw_cost needs two non-empty sequences")
    prev = np.full(m + 1, np.inf)  # row i − 1 of D, column 0 included
    prev[0] = 0.0
    for i in range(n):
        prev = np.concatenate([[np.inf], _scan(c[i], np.minimum(prev[:-1], prev[1:]))])
    return float(prev[m])
