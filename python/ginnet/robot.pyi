# Type stub of ginnet.robot: what python/ginnet/robot.py re-exports from the extension.
from ._ginnet import Camera as Camera, Robot as Robot, plan as plan
