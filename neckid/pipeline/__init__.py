"""End-to-end pipelines built from the other packages (the demo)."""

from neckid.pipeline.demo import DemoConfig, run_demo

__all__ = ["DemoConfig", "run_demo"]
