"""Analytical kinematics of the cable-driven joints, as pure numpy functions (SI units)."""

from neckid.kinematics.constant_curvature import (
    ForwardResult,
    anchor_points,
    arc_offsets,
    cable_lengths,
    cable_lengths_chord,
    forward_from_motor_angles,
    forward_kinematics,
    forward_kinematics_newton,
    forward_newton,
    lengths_from_motor_angles,
    motor_angles,
    motor_angles_from_lengths,
    motor_angles_scalar,
    rest_cable_length,
)
from neckid.kinematics.imu import (
    pitch_roll_from_pose,
    pose_from_pitch_roll,
    pose_from_quaternion,
    quaternion_from_pose,
)
from neckid.kinematics.rotation import platform_normal, rotation_matrix
from neckid.kinematics.spring import (
    SpringConstants,
    SpringState,
    planar_one_cable_tension,
    spring_constants,
    spring_static,
)
from neckid.kinematics.routed import (
    routed_forward,
    routed_lengths,
    routed_motor_angles,
    routed_motor_angles_scalar,
)

__all__ = [
    "ForwardResult",
    "anchor_points",
    "arc_offsets",
    "cable_lengths",
    "cable_lengths_chord",
    "forward_from_motor_angles",
    "forward_kinematics",
    "forward_kinematics_newton",
    "forward_newton",
    "lengths_from_motor_angles",
    "motor_angles",
    "motor_angles_from_lengths",
    "motor_angles_scalar",
    "pitch_roll_from_pose",
    "platform_normal",
    "pose_from_pitch_roll",
    "pose_from_quaternion",
    "quaternion_from_pose",
    "rest_cable_length",
    "rotation_matrix",
    "routed_forward",
    "routed_lengths",
    "routed_motor_angles",
    "routed_motor_angles_scalar",
    "SpringConstants",
    "SpringState",
    "planar_one_cable_tension",
    "spring_constants",
    "spring_static",
]
