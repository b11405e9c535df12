"""ginnet.robot: the arm (FK, joint-limited IK), the camera, and an image grasp planned into joint targets."""
from ._ginnet import Camera, Robot, plan

__all__ = ["Camera", "Robot", "plan"]
