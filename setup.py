# Installed by catkin_python_setup(); do not run directly.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=[
    'tams_pour', 'tams_pour.geometry', 'tams_pour.cell', 'tams_pour.motion', 'tams_pour.arm',
    'tams_pour.planning', 'tams_pour.liquid', 'tams_pour.control', 'tams_pour.lab',
    'tams_pour.sim', 'tams_pour.ros', 'tams_pour.bridge', 'tams_pour.nodes'],
    package_dir={'': 'src'}))
