"""IMU samples from the trajectory spline's derivatives, with the noise model of
the EuRoC ADIS16448 (discrete white noise std = density / sqrt(dt); bias random
walk increment std = random_walk * sqrt(dt) per sample)."""
import numpy as np

from .camera import read_asl_yaml
from .paths import imu0_yaml

GRAVITY = 9.81
# EuRoC V1_01's estimated biases at take-off, rounded: realistic, small, nonzero
DEFAULT_BIAS_GYRO = (-0.0022, 0.0208, 0.0757)
DEFAULT_BIAS_ACC = (-0.0180, 0.0660, 0.0310)


def euroc_imu_noise(path=None):
    path = str(path or imu0_yaml())
    d = read_asl_yaml(path)
    keys = ("gyroscope_noise_density", "gyroscope_random_walk",
            "accelerometer_noise_density", "accelerometer_random_walk", "rate_hz")
    for key in keys:
        if key not in d:
            raise KeyError("%s: missing key '%s'" % (path, key))
    return {k: float(d[k]) for k in keys}


def ideal_imu(trajectory, t, gravity=GRAVITY):
    """Noise-free gyro (body rate in body frame) and accelerometer (specific force
    in body frame: R_w_b^T (a_w + g e_z)) at relative times t."""
    k = trajectory.kinematics(t)
    f_w = k["a_w"] + np.array([0.0, 0.0, gravity])
    acc = np.einsum("nji,nj->ni", k["R_w_b"], f_w)
    return k["omega_b"], acc, k


def add_noise(rng, gyro, acc, dt, noise, bias_gyro0, bias_acc0, enabled=True):
    """Returns measured gyro, acc and the true biases at every sample."""
    n = len(gyro)
    sq = np.sqrt(dt)
    if not enabled:
        bg = np.tile(np.asarray(bias_gyro0, float), (n, 1))
        ba = np.tile(np.asarray(bias_acc0, float), (n, 1))
        return gyro + bg, acc + ba, bg, ba
    # draw all four streams in a fixed order: deterministic for a seed
    wg = rng.standard_normal((n, 3)) * (noise["gyroscope_noise_density"] / sq)
    wa = rng.standard_normal((n, 3)) * (noise["accelerometer_noise_density"] / sq)
    dbg = rng.standard_normal((n, 3)) * (noise["gyroscope_random_walk"] * sq)
    dba = rng.standard_normal((n, 3)) * (noise["accelerometer_random_walk"] * sq)
    dbg[0] = 0.0
    dba[0] = 0.0
    bg = np.asarray(bias_gyro0, float) + np.cumsum(dbg, axis=0)
    ba = np.asarray(bias_acc0, float) + np.cumsum(dba, axis=0)
    return gyro + bg + wg, acc + ba + wa, bg, ba
