"""Locations of the repository and of the shared read-only data."""
import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def shared_data_dir():
    """../shared/data relative to the repository root, or $TD_VIO_SHARED_DATA."""
    env = os.environ.get("TD_VIO_SHARED_DATA")
    path = Path(env) if env else (REPO_ROOT / ".." / "shared" / "data")
    path = path.resolve()
    if not path.is_dir():
        raise FileNotFoundError(
            "td_vio shared data folder not found: %s (set TD_VIO_SHARED_DATA)" % path)
    return path


def euroc_gt_file(sequence):
    """TUM ground-truth file of an EuRoC sequence, e.g. 'V1_01_easy' or 'V1_01'."""
    gt_dir = shared_data_dir() / "euroc_gt"
    exact = gt_dir / (sequence if sequence.endswith(".txt") else sequence + ".txt")
    if exact.is_file():
        return exact
    matches = sorted(p for p in gt_dir.glob(sequence + "*.txt") if "original" not in p.name)
    if len(matches) == 1:
        return matches[0]
    names = sorted(p.stem for p in gt_dir.glob("*.txt"))
    raise FileNotFoundError("unknown EuRoC sequence '%s'; available: %s" % (sequence, ", ".join(names)))


def cam0_yaml():
    return shared_data_dir() / "euroc_v101_micro" / "mav0" / "cam0" / "sensor.yaml"


def imu0_yaml():
    return shared_data_dir() / "euroc_v101_micro" / "mav0" / "imu0" / "sensor.yaml"


def textures_dir():
    return shared_data_dir() / "textures"


def euroc_gt_csv(sequence):
    """EuRoC-layout ground truth csv (with velocity and biases) of a sequence, or
    None when only the TUM file exists."""
    path = euroc_gt_file(sequence).with_suffix(".csv")
    return path if path.is_file() else None


def euroc_imu_dir(sequence):
    """Folder with the recorded imu0.csv and cam0_timestamps.txt of a flight."""
    base = shared_data_dir() / "euroc_imu"
    name = euroc_gt_file(sequence).stem
    path = base / name
    if not (path / "imu0.csv").is_file():
        names = sorted(p.name for p in base.iterdir() if (p / "imu0.csv").is_file())
        raise FileNotFoundError("no recorded IMU for EuRoC sequence '%s'; available: %s"
                                % (name, ", ".join(names)))
    return path
