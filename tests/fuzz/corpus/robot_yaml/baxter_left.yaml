# Baxter left arm: the project's own kinematic description (from baxter_common v1.2.0 baxter.urdf facts).
#
# Convention (as in URDF): every joint is "origin transform, then rotation q about `axis`".
# Origins use xyz in metres and rpy in radians with R = Rz(yaw)·Ry(pitch)·Rx(roll).
# A real Baxter publishes its own calibrated /robot_description; copy its values here when they differ
# (e.g. a per-robot arm mount about 1 cm away from the nominal one).
name: baxter_left
base_frame: base

# Fixed transforms from `base` to the frame the first joint origin is expressed in.
mount:
  - {name: torso_t0, xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
  - {name: left_torso_arm_mount, xyz: [0.024645, 0.219645, 0.118588], rpy: [0.0, 0.0, 0.7854]}

# Revolute joints in Baxter SDK order; limits from the URDF (position rad, velocity rad/s, effort N·m).
joints:
  - {name: left_s0, origin: {xyz: [0.055695, 0.0, 0.011038], rpy: [0.0, 0.0, 0.0]}, axis: [0, 0, 1],
     lower: -1.70167993878, upper: 1.70167993878, velocity: 1.5, effort: 50}
  - {name: left_s1, origin: {xyz: [0.069, 0.0, 0.27035], rpy: [-1.57079632679, 0.0, 0.0]}, axis: [0, 0, 1],
     lower: -2.147, upper: 1.047, velocity: 1.5, effort: 100}
  - {name: left_e0, origin: {xyz: [0.102, 0.0, 0.0], rpy: [1.57079632679, 0.0, 1.57079632679]}, axis: [0, 0, 1],
     lower: -3.05417993878, upper: 3.05417993878, velocity: 1.5, effort: 50}
  - {name: left_e1, origin: {xyz: [0.069, 0.0, 0.26242], rpy: [-1.57079632679, -1.57079632679, 0.0]}, axis: [0, 0, 1],
     lower: -0.05, upper: 2.618, velocity: 1.5, effort: 50}
  - {name: left_w0, origin: {xyz: [0.10359, 0.0, 0.0], rpy: [1.57079632679, 0.0, 1.57079632679]}, axis: [0, 0, 1],
     lower: -3.059, upper: 3.059, velocity: 4.0, effort: 15}
  - {name: left_w1, origin: {xyz: [0.01, 0.0, 0.2707], rpy: [-1.57079632679, -1.57079632679, 0.0]}, axis: [0, 0, 1],
     lower: -1.57079632679, upper: 2.094, velocity: 4.0, effort: 15}
  - {name: left_w2, origin: {xyz: [0.115975, 0.0, 0.0], rpy: [1.57079632679, 0.0, 1.57079632679]}, axis: [0, 0, 1],
     lower: -3.059, upper: 3.059, velocity: 4.0, effort: 15}

# Fixed frames after the last joint (`left_wrist`), each relative to the previous one in this list.
# Static baxter.urdf v1.2.0: left_hand +0.11355 z, left_gripper_base +0, left_gripper +0.025 z.
# Other gripper variants (change the last two entries):
#   xacro electric gripper, extended_narrow fingers: left_gripper_base +0.025 z, left_gripper +0.1327 z;
#   standard_narrow / standard_wide fingers:        left_gripper_base +0.025 z, left_gripper +0.095 z;
#   null gripper: both +0.
tip_frames:
  - {name: left_hand, xyz: [0.0, 0.0, 0.11355], rpy: [0.0, 0.0, 0.0]}
  - {name: left_gripper_base, xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
  - {name: left_gripper, xyz: [0.0, 0.0, 0.025], rpy: [0.0, 0.0, 0.0]}

# The frame IK and grasp planning solve for.
tool_frame: left_gripper

# baxter_interface Limb.move_to_neutral() pose; the default IK seed.
neutral: [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]

# Rethink electric parallel gripper, fingers in slot 2 with paddle tips ("inner" pad gap, approx.).
# closing_axis: finger travel direction in the tool frame; approach_axis: the direction the tool moves in.
gripper:
  closing_axis: [0, 1, 0]
  approach_axis: [0, 0, 1]
  min_opening_m: 0.016
  max_opening_m: 0.058
