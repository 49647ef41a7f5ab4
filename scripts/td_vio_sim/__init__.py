"""td_vio simulator: EuRoC-like visual-inertial bags rendered along real EuRoC
trajectories or hand-held walks, with simulated or recorded IMU, injected
camera-IMU time offsets, global or rolling shutter and the faults of real
sensors."""

__version__ = "0.1.0"
