# Installed by catkin_python_setup(); do not run directly.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=[
    'tams_pour', 'tams_pour.core', 'tams_pour.ros', 'tams_pour.bridge', 'tams_pour.nodes'],
    package_dir={'': 'src'}))
