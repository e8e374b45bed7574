"""Dynamic time warping between two sequences of pose samples (DeepMimic's
DynamicTimeWarper, spec §12).

D is (N+1)×(M+1) with D[0, 0] = 0 and the rest of row and column 0 infinite;
D[i, j] = c(a_{i−1}, b_{j−1}) + min(D[i−1, j−1], D[i−1, j], D[i, j−1]); the cost is D[N, M]
(not divided by the length). c = mean over entries of the Euclidean distance. The recursion
is evaluated one anti-diagonal at a time, whose cells depend only on the two before it.
"""

import numpy as np

_ROWS_PER_BLOCK = 64  # bounds the temporary (rows × M × J × 3) array of the cost matrix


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


def dtw_cost(a: np.ndarray, b: np.ndarray) -> float:
    """DTW cost between sample sequences (N, J, D) and (M, J, D); N, M >= 1."""
    c = cost_matrix(a, b)
    n, m = c.shape
    if n == 0 or m == 0:
        raise ValueError("dtw_cost needs two non-empty sequences")
    d = np.full((n + 1, m + 1), np.inf)
    d[0, 0] = 0.0
    for s in range(2, n + m + 1):  # anti-diagonal i + j = s over cells i, j >= 1
        i = np.arange(max(1, s - m), min(n, s - 1) + 1)
        j = s - i
        best = np.minimum(np.minimum(d[i - 1, j - 1], d[i - 1, j]), d[i, j - 1])
        d[i, j] = c[i - 1, j - 1] + best
    return float(d[n, m])
