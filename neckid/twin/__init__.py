"""The virtual neck: rod statics, loads, imperfections, drives, IMU and simulation (issue 3)."""

from neckid.twin.config import TwinConfig, load_twin_config, twin_config_from_dict
from neckid.twin.neck import VirtualNeck
from neckid.twin.statics import SettleResult

__all__ = ["SettleResult", "TwinConfig", "VirtualNeck", "load_twin_config", "twin_config_from_dict"]
