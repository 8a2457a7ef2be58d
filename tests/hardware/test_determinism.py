"""Lock-step with SYNC is deterministic: the same run gives the same frames and the same log,
also with other node ids."""

import numpy as np
from hw_helpers import read_trace, short_trajectory

from neckid.cli.cmd_deploy import deploy
from neckid.hardware.config import HardwareConfig
from neckid.ik import analytical_ik
from neckid.logs.reader import read_log
from neckid.necks import get_neck


def test_same_run_same_frames(tmp_path):
    g = get_neck("thesis-soft")
    ik = analytical_ik(g)
    cfg = HardwareConfig(node_ids=(31, 32, 33))
    runs = []
    for k in range(2):
        deploy(g, ik, short_trajectory(0.3), mode="pp", log_path=tmp_path / f"{k}.mcap",
               can_trace=tmp_path / f"{k}.asc", start_ns=0, config=cfg)
        frames = [(f.can_id, f.data) for f in read_trace(tmp_path / f"{k}.asc")]
        runs.append((frames, read_log(tmp_path / f"{k}.mcap").frame))
    (fa, la), (fb, lb) = runs
    assert fa == fb
    assert {cid & 0x7F for cid, _ in fa if cid & ~0x7F == 0x180} == {31, 32, 33}
    cols = ["theta1_rad", "theta2_rad", "theta3_rad", "qx", "qy", "qz", "qw"]
    np.testing.assert_array_equal(la[cols].to_numpy(), lb[cols].to_numpy())
