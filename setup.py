"""Package list for setuptools (the rest of the metadata is in pyproject.toml).

pyproject.toml cannot both discover packages and map one more folder into them:
the top-level ``configs/`` folder ships inside the wheel as ``neckid.configs``, so
an installed neckid finds its neck presets and configs without a source tree.
"""

from setuptools import find_namespace_packages, find_packages, setup

CONFIG_KINDS = [f"neckid.configs.{name}" for name in find_namespace_packages(where="configs")]

setup(
    packages=find_packages(include=["neckid", "neckid.*"]) + ["neckid.configs", *CONFIG_KINDS],
    package_dir={"neckid.configs": "configs"},
    package_data={**{name: ["*.yaml"] for name in CONFIG_KINDS},
                  "neckid.hardware": ["ipos.eds"]},  # the drives' object dictionary
)
