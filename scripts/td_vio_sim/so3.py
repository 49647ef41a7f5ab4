"""Vectorised SO(3) helpers. Quaternions are Hamilton, stored (x, y, z, w) as in
TUM files and scipy; rotation matrices R_a_b map b-frame vectors into frame a."""
import numpy as np
from scipy.spatial.transform import Rotation


def exp(phi):
    """Rotation vectors (..., 3) -> matrices (..., 3, 3)."""
    phi = np.asarray(phi, dtype=float)
    shape = phi.shape[:-1]
    return Rotation.from_rotvec(phi.reshape(-1, 3)).as_matrix().reshape(shape + (3, 3))


def log(R):
    """Matrices (..., 3, 3) -> rotation vectors (..., 3)."""
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape(shape + (3,))


def quat_to_matrix(q_xyzw):
    q = np.asarray(q_xyzw, dtype=float)
    shape = q.shape[:-1]
    return Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(shape + (3, 3))


def matrix_to_quat(R):
    """Matrices -> unit quaternions (x, y, z, w) with w >= 0."""
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    q *= np.where(q[:, 3:4] < 0.0, -1.0, 1.0)
    return q.reshape(shape + (4,))


def hat(w):
    w = np.asarray(w, dtype=float)
    W = np.zeros(w.shape[:-1] + (3, 3))
    W[..., 0, 1] = -w[..., 2]
    W[..., 0, 2] = w[..., 1]
    W[..., 1, 0] = w[..., 2]
    W[..., 1, 2] = -w[..., 0]
    W[..., 2, 0] = -w[..., 1]
    W[..., 2, 1] = w[..., 0]
    return W


def angle_between(R_a, R_b):
    """Geodesic angle (rad) between rotation matrices, vectorised."""
    return np.linalg.norm(log(np.swapaxes(R_a, -1, -2) @ R_b), axis=-1)
