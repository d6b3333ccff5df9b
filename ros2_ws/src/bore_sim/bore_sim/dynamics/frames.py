"""The one conversion between the paper's module frame and REP 103.

Paper frame (dynamics library): x along the tunnel axis toward the drill, y up, z to the right
pad. REP 103 (URDF, simulator, messages): x forward, y left, z up. Hence
``(x, y, z)_rep = (x_p, -z_p, y_p)``, a proper rotation (det +1), so it maps rotations,
angular velocities, moments and spatial vectors by the same matrix.
"""

from __future__ import annotations

import numpy as np

# Rows: REP axes expressed in paper coordinates.
PAPER_TO_REP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
REP_TO_PAPER = PAPER_TO_REP.T


def vector_paper_to_rep(v: np.ndarray) -> np.ndarray:
    """A 3-vector (position, velocity, force, moment) from paper to REP 103 coordinates."""
    return PAPER_TO_REP @ np.asarray(v, dtype=float)


def vector_rep_to_paper(v: np.ndarray) -> np.ndarray:
    return REP_TO_PAPER @ np.asarray(v, dtype=float)


def rotation_paper_to_rep(rotation: np.ndarray) -> np.ndarray:
    """A rotation matrix between two paper-convention frames, re-expressed in REP 103 axes."""
    return PAPER_TO_REP @ np.asarray(rotation, dtype=float) @ REP_TO_PAPER


def rotation_rep_to_paper(rotation: np.ndarray) -> np.ndarray:
    return REP_TO_PAPER @ np.asarray(rotation, dtype=float) @ PAPER_TO_REP


def spatial_paper_to_rep(v: np.ndarray) -> np.ndarray:
    """A spatial motion [w; v] or force [n; f] vector (6,) from paper to REP 103 coordinates."""
    v = np.asarray(v, dtype=float)
    return np.concatenate((PAPER_TO_REP @ v[:3], PAPER_TO_REP @ v[3:]))


def spatial_rep_to_paper(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return np.concatenate((REP_TO_PAPER @ v[:3], REP_TO_PAPER @ v[3:]))
