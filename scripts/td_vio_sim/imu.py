"""IMU samples from the trajectory spline's derivatives, with the noise model of
the EuRoC ADIS16448 (discrete white noise std = density / sqrt(dt); bias random
walk increment std = random_walk * sqrt(dt) per sample) or a custom one given
with VINS-Mono's meaning (white noise std = acc_n per reading; bias increment
std = acc_w * dt per sample, as td_vio's preintegration assumes); and the bag
faults of real IMU drivers (duplicate stamps, swapped neighbours)."""
import numpy as np

from .camera import read_asl_yaml
from .paths import imu0_yaml

GRAVITY = 9.81
# EuRoC V1_01's estimated biases at take-off, rounded: realistic, small, nonzero
DEFAULT_BIAS_GYRO = (-0.0022, 0.0208, 0.0757)
DEFAULT_BIAS_ACC = (-0.0180, 0.0660, 0.0310)
# consumer MEMS (phone, RealSense) turn-on biases, per axis magnitude
CONSUMER_BIAS_GYRO_RANGE = (0.01, 0.03)
CONSUMER_BIAS_ACC_RANGE = (0.05, 0.15)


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
    sq = np.sqrt(dt)
    return _measure(rng, gyro, acc, noise["gyroscope_noise_density"] / sq, noise["accelerometer_noise_density"] / sq,
                    noise["gyroscope_random_walk"] * sq, noise["accelerometer_random_walk"] * sq,
                    bias_gyro0, bias_acc0, enabled)


def add_noise_vins(rng, gyro, acc, dt, noise, bias_gyro0, bias_acc0, enabled=True):
    """As add_noise, with VINS-Mono's noise keys (acc_n, gyr_n, acc_w, gyr_w):
    one reading's white noise has std acc_n, one step of dt moves a bias by
    N(0, (acc_w dt)^2) - exactly what a VINS-Mono YAML with these values tells
    the estimator."""
    return _measure(rng, gyro, acc, noise["gyr_n"], noise["acc_n"], noise["gyr_w"] * dt, noise["acc_w"] * dt,
                    bias_gyro0, bias_acc0, enabled)


def _measure(rng, gyro, acc, white_gyro, white_acc, step_gyro, step_acc, bias_gyro0, bias_acc0, enabled):
    """Readings with white noise of the given per-sample stds and biases that
    walk by steps of the given stds; also returns the true biases."""
    n = len(gyro)
    if not enabled:
        bg = np.tile(np.asarray(bias_gyro0, float), (n, 1))
        ba = np.tile(np.asarray(bias_acc0, float), (n, 1))
        return gyro + bg, acc + ba, bg, ba
    # draw all four streams in a fixed order: deterministic for a seed
    wg = rng.standard_normal((n, 3)) * white_gyro
    wa = rng.standard_normal((n, 3)) * white_acc
    dbg = rng.standard_normal((n, 3)) * step_gyro
    dba = rng.standard_normal((n, 3)) * step_acc
    dbg[0] = 0.0
    dba[0] = 0.0
    bg = np.asarray(bias_gyro0, float) + np.cumsum(dbg, axis=0)
    ba = np.asarray(bias_acc0, float) + np.cumsum(dba, axis=0)
    return gyro + bg + wg, acc + ba + wa, bg, ba


def random_bias(rng, magnitude_range):
    """Turn-on bias: per axis |b| uniform in magnitude_range, random sign."""
    lo, hi = magnitude_range
    return (rng.uniform(lo, hi, 3) * rng.choice([-1.0, 1.0], 3)).tolist()


def bag_order(imu_ns, duplicate_fraction, reorder_fraction, rng, delay_ns=100_000):
    """The order in which a real driver's readings reach a bag.

    Returns (receive_ns, index): message j is reading index[j], written with
    bag (receive) time receive_ns[j], which never decreases. Without faults
    this is every reading once, received at its own stamp. Faults:
    - duplicates: round(duplicate_fraction * n) readings are written a second
      time (same stamp, same values), received delay_ns after the first;
    - reordering: round(reorder_fraction * n) pairs of neighbours k, k+1 reach
      the bag as k+1, k (reading k received delay_ns after k+1), so the header
      stamps step back once per pair.
    Pairs and duplicates never share a reading."""
    n = len(imu_ns)
    index = list(range(n))
    n_pairs = int(round(reorder_fraction * n))
    n_dup = int(round(duplicate_fraction * n))
    if n_pairs == 0 and n_dup == 0:
        return np.asarray(imu_ns, np.int64).copy(), np.arange(n)
    # pair starts from disjoint slots of 3 readings (k, k+1 and a free one
    # after), so pairs neither overlap nor touch; not at the ends of the stream
    slot_ids = np.arange(1, max(1, (n - 2) // 3))
    slots = rng.choice(slot_ids, size=min(n_pairs, len(slot_ids)), replace=False) * 3
    pair_start = np.sort(slots)
    in_pair = np.zeros(n, bool)
    in_pair[pair_start] = in_pair[pair_start + 1] = True
    candidates = np.nonzero(~in_pair)[0]
    dup = np.sort(rng.choice(candidates, size=min(n_dup, len(candidates)), replace=False))
    is_dup = np.zeros(n, bool)
    is_dup[dup] = True
    swap = np.zeros(n, bool)
    swap[pair_start] = True
    receive, order = [], []
    k = 0
    while k < n:
        if swap[k]:
            receive += [int(imu_ns[k + 1]), int(imu_ns[k + 1]) + delay_ns]
            order += [k + 1, k]
            k += 2
            continue
        receive.append(int(imu_ns[k]))
        order.append(k)
        if is_dup[k]:
            receive.append(int(imu_ns[k]) + delay_ns)
            order.append(k)
        k += 1
    return np.asarray(receive, np.int64), np.asarray(order)
