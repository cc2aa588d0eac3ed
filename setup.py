# The project's Python package (whereami_tools: metrics, statistics, trial orchestration and
# the experiment report), installed by catkin_python_setup(); see src/whereami_tools/.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=["whereami_tools"], package_dir={"": "src"}))
