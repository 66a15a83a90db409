"""The ROS-free subpackages import no ROS: every module of geometry, cell, motion, arm, planning,
liquid, control, lab and sim, and the leaves, loads with rospy & co. blocked."""
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(HERE, '..', '..', 'src')

PROGRAM = r'''
import importlib, pkgutil, sys
class Block:
    def find_spec(self, name, path=None, target=None):
        top = name.split('.')[0]
        if top in ('rospy', 'rosbag', 'roslib', 'tf', 'tf2_ros', 'actionlib', 'genpy') or \
                top.endswith('_msgs') or top in ('tams_pour.msg', 'tams_pour.srv'):
            raise ImportError('blocked ROS import: ' + name)
sys.meta_path.insert(0, Block())
names = ['tams_pour.errors', 'tams_pour.files', 'tams_pour.warm_up']
for sub in ('geometry', 'cell', 'motion', 'arm', 'planning', 'liquid', 'control', 'lab', 'sim'):
    package = importlib.import_module('tams_pour.' + sub)
    names += ['tams_pour.%s.%s' % (sub, m.name) for m in pkgutil.iter_modules(package.__path__)]
for name in names:
    importlib.import_module(name)
print(len(names))
'''


def test_every_core_module_imports_without_ros():
    env = dict(os.environ, PYTHONPATH=os.path.abspath(SRC))
    out = subprocess.run([sys.executable, '-c', PROGRAM], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) >= 50
