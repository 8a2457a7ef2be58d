"""The CAN hardware layer: CiA 402 iPOS drives on canopen, simulated drives, the neck as a plant.

Modules: ``config`` (:class:`HardwareConfig`), ``units`` (counts <-> rad),
``protocol`` (named CANopen values, the EDS), ``ipos`` (the host's drive),
``simulated`` (iPOS slaves on the virtual bus over the virtual neck), ``neck``
(:class:`CanNeck`, the plant), ``bus`` (buses by name, CAN traces), ``imu_serial``
(the Arduino MPU-9250 and 3DM-GX5 readers).
"""

from neckid.hardware.config import HardwareConfig
from neckid.hardware.neck import CanNeck, Fault, HardwareFault
from neckid.hardware.units import counts_per_rad, counts_to_rad, rad_to_counts

__all__ = ["CanNeck", "Fault", "HardwareConfig", "HardwareFault", "counts_per_rad", "counts_to_rad",
           "rad_to_counts"]
