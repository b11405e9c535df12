# Type stub of the package ginnet: what python/ginnet/__init__.py re-exports from the extension.
from ._ginnet import Grasp as Grasp, Model as Model, __version__ as __version__, load as load
from ._ginnet import read_depth as read_depth, read_rgb as read_rgb, shared_dir as shared_dir
from ._ginnet import Camera as Camera, Robot as Robot, plan as plan
from . import robot as robot
from ._ginnet import Dataset as Dataset, evaluate as evaluate
from ._ginnet import train as train
