"""The main job on the embedded default: ``neckid demo``.

Step 1, kinematics: for every preset, a pose grid through the analytical IK and
back through its DK, with the round-trip error, and a PNG of the motor angles
over the workspace.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from neckid.ik import analytical_ik
from neckid.necks import get_neck, list_necks

__all__ = ["DemoConfig", "run_demo"]


@dataclass(frozen=True)
class DemoConfig:
    out: str = "runs/demo"
    neck: str = "thesis-soft"
    seed: int = 0
    quick: bool = False


def _kinematics_step(out: Path) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = {}
    inc = np.linspace(0.0, 40.0, 41)
    ori = np.linspace(0.0, 360.0, 73)
    I, O = np.meshgrid(inc, ori, indexing="ij")
    fig, axes = plt.subplots(len(list_necks()), 3, figsize=(11, 3.2 * len(list_necks())),
                             subplot_kw={"projection": "polar"}, squeeze=False)
    for row, name in enumerate(list_necks()):
        ik = analytical_ik(get_neck(name))
        theta = ik.motor_angles(I.ravel(), O.ravel())
        back = ik.forward(theta)
        a_err = np.abs(np.degrees(back.inclination) - I.ravel()).max()
        moving = I.ravel() > 0
        b_err = np.abs((np.degrees(back.orientation[moving]) - O.ravel()[moving] + 180) % 360 - 180).max()
        summary[name] = {"model": ik.model_id, "poses": int(I.size),
                         "max_roundtrip_error_deg": float(max(a_err, b_err)),
                         "motor_angle_range_rad": [float(theta.min()), float(theta.max())]}
        for k in range(3):
            ax = axes[row, k]
            mesh = ax.pcolormesh(np.radians(O), I, theta[:, k].reshape(I.shape), shading="auto",
                                 cmap="coolwarm")
            ax.set_title(f"{name}: theta{k + 1} (rad)", fontsize=9)
            fig.colorbar(mesh, ax=ax, shrink=0.7)
    fig.suptitle("Analytical IK over the workspace (radius: inclination deg; angle: orientation)")
    fig.tight_layout()
    fig.savefig(out / "kinematics.png", dpi=90)
    plt.close(fig)
    return summary


def run_demo(config: DemoConfig) -> dict:
    """Run the demo pipeline; writes ``summary.json`` and plots under ``config.out``."""
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    summary = {"config": asdict(config), "kinematics": _kinematics_step(out)}
    summary["wall_time_s"] = time.perf_counter() - t0
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
