"""The deployment install: a wheel, unpacked outside the source tree, serves every model kind
and runs ``neckid ik --model`` where torch, scikit-learn and matplotlib cannot be imported.

The models are trained here, in the test process (with torch), and written as model
folders; the child process sees only the unpacked wheel (plus the environment's
site-packages) and an import blocker for the training libraries.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import neckid

SOURCE = Path(neckid.__file__).resolve().parents[1]

BLOCKER = '''
import importlib.abc, sys
class _Blocked(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("torch", "sklearn", "matplotlib"):
            raise ImportError(f"{name} is not installed here (deployment install)")
        return None
sys.meta_path.insert(0, _Blocked())
'''

CHILD = '''
import json, sys
from pathlib import Path
import neckid
from neckid.ik import load_model
from neckid.necks.presets import configs_dir
site = Path(sys.argv[1]).resolve()
assert Path(neckid.__file__).resolve().is_relative_to(site), neckid.__file__
assert configs_dir().resolve().is_relative_to(site), configs_dir()
out = {}
for folder in sys.argv[2:]:
    ik = load_model(folder)
    out[folder] = {"kind": ik.model_kind,
                   "batch": ik.motor_angles([0.0, 12.5, 30.0], [0.0, 200.0, 359.0]).tolist(),
                   "one": ik.motor_angles(20.0, 90.0).tolist()}
from neckid.cli.main import main
code = main(["ik", "--neck", "thesis-soft", "--model", sys.argv[2],
             "--inclination", "20", "--orientation", "90", "--json"])
assert code in (0, None), code
blocked = [m for m in ("torch", "sklearn", "matplotlib") if m in sys.modules]
assert not blocked, blocked
print("RESULT " + json.dumps(out))
'''


def _build_wheel(tmp: Path) -> Path:
    """Build the wheel from a copy of the sources (the source tree stays untouched)."""
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "setup.py", "README.md", "LICENSE"):
        shutil.copy2(SOURCE / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(SOURCE / "neckid", src / "neckid", ignore=ignore)
    shutil.copytree(SOURCE / "configs", src / "configs", ignore=ignore)
    dist = tmp / "dist"
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                           "-q", "-w", str(dist), str(src)], capture_output=True, text=True,
                          timeout=300, cwd=tmp)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (wheel,) = dist.glob("neckid-*.whl")
    return wheel


@pytest.fixture(scope="module")
def model_folders(tmp_path_factory):
    """An mlp, a calibrated, a hybrid and an ensemble folder, trained on a small CC dataset."""
    pytest.importorskip("torch")
    from neckid.datasets.generator import generate_dataset
    from neckid.ik import CalibratedAnalyticalIK, ConstantCurvatureIK, ResidualConfig
    from neckid.ik.ensemble import write_ensemble_folder
    from neckid.models.config_train import train_config_from_dict
    from neckid.models.folder import export_model
    from neckid.models.train_hybrid import fit_hybrid
    from neckid.models.trainer import train
    from neckid.necks import get_neck

    tmp = tmp_path_factory.mktemp("models")
    g = get_neck("thesis-soft")
    ds = generate_dataset(ConstantCurvatureIK(g), "thesis-grid-8", samples_per_pose=1, seed=0,
                          noise_pose_deg=0.2)
    cfg = train_config_from_dict({"name": "deploy", "model": {"hidden": [8, 8], "activation": "tanh",
                                                              "orientation_encoding": "tilt"},
                                  "trainer": {"epochs": 3, "seed": 0}})
    mlp = export_model(train(cfg, ds, progress=False), tmp / "mlp", g)
    cal = CalibratedAnalyticalIK.fit_dataset(g, ds).export(tmp / "cal")
    hyb = fit_hybrid(g, ds, config=ResidualConfig(hidden=(4,), epochs=2)).export(tmp / "hyb")
    seed1 = export_model(train(cfg.with_overrides(seed=1), ds, progress=False), tmp / "mlp-1", g)
    ens = write_ensemble_folder(tmp / "ens", [mlp, seed1], seeds=[0, 1])
    return [mlp, cal, hyb, ens]


def test_wheel_serves_every_kind_without_training_libraries(tmp_path, model_folders):
    from neckid.ik import load_model

    wheel = _build_wheel(tmp_path)
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as z:
        z.extractall(site)
    assert (site / "neckid" / "configs" / "necks" / "thesis-soft.yaml").is_file()
    run = tmp_path / "run"
    run.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NECKID_CONFIGS")}
    env["PYTHONPATH"] = str(site)
    proc = subprocess.run([sys.executable, "-c", BLOCKER + CHILD, str(site),
                           *map(str, model_folders)],
                          capture_output=True, text=True, timeout=120, cwd=run, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    cli = json.loads("\n".join(lines[:-1]))
    result = json.loads(lines[-1].removeprefix("RESULT "))
    assert [result[str(f)]["kind"] for f in model_folders] == ["mlp", "calibrated-cc", "hybrid-cc",
                                                               "ensemble"]
    for folder in model_folders:
        here = load_model(folder)  # the same folder, served by the source tree
        np.testing.assert_allclose(result[str(folder)]["batch"],
                                   here.motor_angles([0.0, 12.5, 30.0], [0.0, 200.0, 359.0]),
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(result[str(folder)]["one"], here.motor_angles(20.0, 90.0),
                                   rtol=0, atol=1e-12)
    assert cli["model"] == load_model(model_folders[0]).model_id
    np.testing.assert_allclose(cli["motor_angles_rad"], result[str(model_folders[0])]["one"],
                               rtol=0, atol=1e-12)


def test_the_blocker_blocks(tmp_path):
    proc = subprocess.run([sys.executable, "-c", BLOCKER + "import torch"], capture_output=True,
                          text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode != 0 and "not installed here" in proc.stderr
