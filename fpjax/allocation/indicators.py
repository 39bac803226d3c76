"""Quality of a front: IGD exactly as the paper's Eq. 25, and hypervolume (moocore).

Every function takes minimised objectives [K, m] as numpy arrays (negate min_distance first).
"""

from __future__ import annotations

import numpy as np


def nondominated(points: np.ndarray) -> np.ndarray:
    """[K] bool: the points no other point dominates (duplicates all kept)."""
    p = np.asarray(points, dtype=np.float64)
    le = np.all(p[:, None, :] <= p[None, :, :], axis=-1)
    lt = np.any(p[:, None, :] < p[None, :, :], axis=-1)
    return ~np.any(le & lt, axis=0)


def igd(front: np.ndarray, reference: np.ndarray) -> float:
    """Eq. 25: IGD(PF, PF*) = sqrt(sum over a in PF* of min over b in PF of ||a - b||^2) / |PF*|, both
    normalised by PF*'s minimum and maximum in each objective (an objective PF* holds constant is left
    unscaled). Note the square root over the whole sum, as the paper writes it."""
    ref = np.asarray(reference, dtype=np.float64)
    pf = np.asarray(front, dtype=np.float64)
    lo, hi = ref.min(axis=0), ref.max(axis=0)
    scale = np.where(hi > lo, hi - lo, 1.0)
    a, b = (ref - lo) / scale, (pf - lo) / scale
    d2 = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1).min(axis=1)
    return float(np.sqrt(d2.sum()) / len(ref))


def hypervolume(front: np.ndarray, reference_point: np.ndarray) -> float:
    """The volume dominated by `front` and bounded by `reference_point` (points beyond it count nothing)."""
    import moocore

    pts = np.asarray(front, dtype=np.float64)
    ref = np.asarray(reference_point, dtype=np.float64)
    pts = pts[np.all(pts < ref, axis=1)]
    if len(pts) == 0:
        return 0.0
    return float(moocore.hypervolume(pts, ref=ref))


def normalised_hypervolume(front: np.ndarray, ideal: np.ndarray, nadir: np.ndarray, margin: float = 0.1) -> float:
    """Hypervolume after mapping [ideal, nadir] to [0, 1]^m, with the reference point 1 + margin in each
    objective; the unit for comparing fronts of different runs on common bounds."""
    ideal, nadir = np.asarray(ideal, dtype=np.float64), np.asarray(nadir, dtype=np.float64)
    scale = np.where(nadir > ideal, nadir - ideal, 1.0)
    return hypervolume((np.asarray(front) - ideal) / scale, np.full(len(ideal), 1.0 + margin))
