"""td_vio's Python packages, td_vio_eval (evaluation, benchmarks) and td_vio_sim (simulator).

catkin_python_setup() in CMakeLists.txt puts them on the devel and install space's PYTHONPATH;
scripts/setup.sh installs them into .venv with `pip install -e`. Name, version and the rest come
from package.xml (catkin requires the two versions to agree)."""
import os

from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(
    package_xml_path=os.path.dirname(os.path.abspath(__file__)),
    packages=["td_vio_eval", "td_vio_sim"],
    package_dir={"": "scripts"},
))
