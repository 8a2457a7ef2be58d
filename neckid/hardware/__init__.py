"""The CAN hardware layer: CiA 402 iPOS drives on canopen, simulated drives, the neck as a plant."""

from neckid.hardware.config import HardwareConfig
from neckid.hardware.units import counts_per_rad, counts_to_rad, rad_to_counts

__all__ = ["HardwareConfig", "counts_per_rad", "counts_to_rad", "rad_to_counts"]
