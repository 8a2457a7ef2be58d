"""The ``neckid`` command line: one module per sub-command (``cmd_<name>.py``)."""

__all__ = ["main"]

from neckid.cli.main import main  # noqa: E402
