"""Uniform B-splines on R^3 and cumulative B-splines on SO(3).

A pose trajectory is R^3 x SO(3): position is a standard uniform B-spline of
degree k, rotation a cumulative B-spline of the same degree (Kim et al. 1995,
Sommer et al. 2020), so both are C^(k-1). With the default k = 5 the
acceleration and angular velocity are C^3, which keeps high-order IMU
integration exact up to the sampling error.

Segment i covers t in [t0 + i dt, t0 + (i+1) dt) and uses control points
i .. i+k. Control point m is centred at t0 + (m - (k-1)/2) dt.
"""
import numpy as np
from scipy import sparse
from scipy.interpolate import BSpline
from scipy.sparse.linalg import spsolve

from . import so3


def _basis_matrix(k):
    """Polynomial coefficients M[j, p] of b_j(u) = sum_p M[j,p] u^p, u in [0,1),
    the weight of control point i+j inside segment i."""
    cardinal = BSpline.basis_element(np.arange(k + 2, dtype=float), extrapolate=True)
    u = np.linspace(0.0, 1.0, 4 * (k + 1))
    M = np.zeros((k + 1, k + 1))
    for j in range(k + 1):
        # b_j(u) is the piece of the cardinal spline on [k-j, k-j+1)
        M[j] = np.polynomial.polynomial.polyfit(u, cardinal(u + k - j), k)
    return M


class UniformBasis:
    def __init__(self, t0, dt, n_segments, k=5):
        self.t0, self.dt, self.n_segments, self.k = float(t0), float(dt), int(n_segments), int(k)
        self.n_ctrl = self.n_segments + self.k
        M = _basis_matrix(self.k)
        self.M = M
        p = np.arange(self.k + 1)
        self.M1 = (M[:, 1:] * p[1:]) / self.dt                 # d/dt coefficients
        self.M2 = (M[:, 2:] * (p[2:] * (p[2:] - 1))) / self.dt ** 2

    @property
    def t_end(self):
        return self.t0 + self.n_segments * self.dt

    def ctrl_times(self):
        return self.t0 + (np.arange(self.n_ctrl) - 0.5 * (self.k - 1)) * self.dt

    def locate(self, t):
        s = (np.asarray(t, dtype=float) - self.t0) / self.dt
        if np.any(s < -1e-9) or np.any(s > self.n_segments + 1e-9):
            raise ValueError("spline evaluated outside [%.3f, %.3f]" % (self.t0, self.t_end))
        i = np.clip(np.floor(s).astype(np.int64), 0, self.n_segments - 1)
        return i, s - i

    def weights(self, u, order=0):
        """(N, k+1) weights b_j(u) (order 0), or their 1st/2nd time derivative."""
        u = np.asarray(u, dtype=float)
        if order == 0:
            U = u[:, None] ** np.arange(self.k + 1)
            return U @ self.M.T
        if order == 1:
            U = u[:, None] ** np.arange(self.k)
            return U @ self.M1.T
        U = u[:, None] ** np.arange(self.k - 1)
        return U @ self.M2.T

    def cumulative(self, u, order=0):
        """lambda_j = sum_{s>=j} b_s for j = 1..k, shape (N, k)."""
        w = self.weights(u, order)
        return np.cumsum(w[:, ::-1], axis=1)[:, ::-1][:, 1:]


class PositionSpline:
    def __init__(self, basis, ctrl):
        self.basis, self.ctrl = basis, np.asarray(ctrl, dtype=float)

    @classmethod
    def fit(cls, basis, t, p, smooth=1e-6):
        """Least squares on all samples plus a tiny second-difference penalty
        (keeps control points determined where samples are sparse, e.g. 20 Hz)."""
        i, u = basis.locate(t)
        W = basis.weights(u)
        k1 = basis.k + 1
        rows = np.repeat(np.arange(len(t)), k1)
        cols = (i[:, None] + np.arange(k1)).ravel()
        A = sparse.csr_matrix((W.ravel(), (rows, cols)), shape=(len(t), basis.n_ctrl))
        n = basis.n_ctrl
        D = sparse.diags([np.ones(n - 2), -2 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2],
                         shape=(n - 2, n))
        N = (A.T @ A + smooth * len(t) / n * (D.T @ D)).tocsc()
        ctrl = np.column_stack([spsolve(N, A.T @ p[:, d]) for d in range(3)])
        return cls(basis, ctrl)

    def eval(self, t, order=0):
        i, u = self.basis.locate(t)
        w = self.basis.weights(u, order)
        idx = i[:, None] + np.arange(self.basis.k + 1)
        return np.einsum("nj,njd->nd", w, self.ctrl[idx])


class RotationSpline:
    """Cumulative B-spline on SO(3): R(t) = P_i prod_j Exp(lambda_j(u) d_{i+j}),
    d_m = Log(P_{m-1}^T P_m)."""

    def __init__(self, basis, ctrl_R):
        self.basis = basis
        self.ctrl_R = np.asarray(ctrl_R, dtype=float)
        self.d = so3.log(np.swapaxes(self.ctrl_R[:-1], 1, 2) @ self.ctrl_R[1:])

    @classmethod
    def fit(cls, basis, R_at, iterations=8):
        """R_at(times) -> target rotations. Control points start at the targets at
        their centre times and are corrected by the residual at those times
        (Jacobi iterations of quasi-interpolation)."""
        tc = np.clip(basis.ctrl_times(), basis.t0, basis.t_end)
        R_target = R_at(tc)
        ctrl = R_target.copy()
        for _ in range(iterations):
            spl = cls(basis, ctrl)
            R_fit, _ = spl.eval(tc)
            ctrl = ctrl @ so3.exp(so3.log(np.swapaxes(R_fit, 1, 2) @ R_target))
        return cls(basis, ctrl)

    def eval(self, t, with_rate=False):
        """Rotation matrices (N,3,3) and, if asked, body angular rate (N,3) with
        R^T dR/dt = hat(omega)."""
        i, u = self.basis.locate(t)
        lam = self.basis.cumulative(u, 0)
        R = self.ctrl_R[i].copy()
        omega = np.zeros((len(i), 3)) if with_rate else None
        lam_dot = self.basis.cumulative(u, 1) if with_rate else None
        for j in range(1, self.basis.k + 1):
            dj = self.d[i + j - 1]          # d_{i+j}, stored at index i+j-1
            A = so3.exp(lam[:, j - 1, None] * dj)
            R = R @ A
            if with_rate:
                omega = np.einsum("nji,nj->ni", A, omega) + lam_dot[:, j - 1, None] * dj
        return R, omega
