"""Trajectories: sequences of (commanded pose, payload, dwell) from configs/trajectories."""

from neckid.trajectories.loader import (
    KINDS,
    list_trajectories,
    load_trajectory,
    trajectories_dir,
    trajectory_from_dict,
)
from neckid.trajectories.trajectory import Trajectory

__all__ = [
    "KINDS",
    "Trajectory",
    "list_trajectories",
    "load_trajectory",
    "trajectories_dir",
    "trajectory_from_dict",
]
