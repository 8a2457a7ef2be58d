"""The virtual neck: a physics-based digital twin with drives, encoders and IMU.

Modules: ``rod`` (Cosserat rod statics), ``loads`` (cables, gravity),
``imperfections`` (as-built offsets), ``statics`` (the batched forward map),
``drive`` (one motor axis, :class:`DriveAxis`), ``imu``, ``simulator`` (time stepping), ``dynamics``
(the head's rocking, opt-in), ``calibrate`` (fit to data/humasoft), ``step_fit`` (the dynamics
fitted on open-loop steps), ``config`` (YAML in configs/twin/).
"""

from neckid.twin.config import TwinConfig, load_twin_config, twin_config_from_dict
from neckid.twin.drive import DriveAxis
from neckid.twin.imu import ImuSample
from neckid.twin.neck import VirtualNeck
from neckid.twin.simulator import NeckSimulator
from neckid.twin.statics import SettleResult

__all__ = ["DriveAxis", "ImuSample", "NeckSimulator", "SettleResult", "TwinConfig", "VirtualNeck",
           "load_twin_config", "twin_config_from_dict"]
