"""neckid: identification and control of cable-driven soft robotic joints.

The public entry points: neck geometries (:mod:`neckid.necks`), the analytical
kinematics (:mod:`neckid.kinematics`) and the one inverse-kinematics interface
with its implementations (:mod:`neckid.ik`).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("neckid")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
