"""td_vio simulator: EuRoC-like visual-inertial bags rendered along real EuRoC
trajectories, with real IMU noise, injected camera-IMU time offsets and
global or rolling shutter."""

__version__ = "0.1.0"
