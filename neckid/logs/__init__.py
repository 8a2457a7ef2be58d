"""Recorded runs: ROS 2 messages in MCAP, the recorder, the reader and salvage."""

from neckid.logs.messages import (
    COMMANDED_POSE_TYPE,
    IMU_TYPE,
    JOINT_STATE_TYPE,
    METADATA_NAME,
    MSGDEFS,
    TOPIC_COMMANDED_POSE,
    TOPIC_IMU,
    TOPIC_JOINT_COMMANDS,
    TOPIC_JOINT_STATES,
    TOPICS,
)
from neckid.logs.reader import DamagedLogWarning, IncompleteLogWarning, LogData, read_log, read_logs
from neckid.logs.recorder import REQUIRED_METADATA, Recorder
from neckid.logs.session import record_run, run_metadata

__all__ = [
    "COMMANDED_POSE_TYPE",
    "DamagedLogWarning",
    "IncompleteLogWarning",
    "IMU_TYPE",
    "JOINT_STATE_TYPE",
    "LogData",
    "METADATA_NAME",
    "MSGDEFS",
    "REQUIRED_METADATA",
    "Recorder",
    "TOPICS",
    "TOPIC_COMMANDED_POSE",
    "TOPIC_IMU",
    "TOPIC_JOINT_COMMANDS",
    "TOPIC_JOINT_STATES",
    "read_log",
    "read_logs",
    "record_run",
    "run_metadata",
]
