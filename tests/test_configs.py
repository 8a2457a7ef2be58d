"""Every config kind has one schema: shipped configs load anywhere, bad ones fail in one line.

* every file in ``configs/`` loads in a fresh interpreter, whatever was imported
  before (the train config's model kinds are a static union, not registered on import);
* a table of bad configs is refused with one line naming the file, the key path,
  the value and the rule;
* YAML numbers such as ``1e-3`` are numbers (YAML 1.2), a quoted "1e-3" is not;
* CLI override flags come from the schema.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from neckid.configio import ConfigLoader, load_yaml
from neckid.errors import ConfigError
from neckid.models.config_train import TrainConfig, load_train_config
from neckid.necks import load_geometry
from neckid.necks.presets import configs_dir
from neckid.search.config_grid import GridConfig, load_grid_config
from neckid.trajectories import load_trajectory
from neckid.twin import TwinConfig, load_twin_config

ROOT = Path(__file__).resolve().parents[1]

# The loader of each config folder (the kind is the folder name).
LOADERS = {
    "necks": "from neckid.necks import load_geometry as load",
    # configs/twin/<neck>.yaml must name its neck; a variant, <neck>-<what>.yaml (e.g.
    # spring-rocking.yaml), must name the neck its stem starts with.
    "twin": "from neckid.twin import load_twin_config as _l\n"
            "from neckid.necks.presets import configs_dir as _c\n"
            "_necks = sorted((q.stem for q in (_c() / 'necks').glob('*.yaml')), key=len, reverse=True)\n"
            "_neck = lambda s: s if s in _necks else next((n for n in _necks if s.startswith(n + '-')), s)\n"
            "load = lambda p: _l(p, neck=_neck(Path(p).stem))",
    "trajectories": "from neckid.trajectories import load_trajectory as load",
    "train": "from neckid.models.config_train import load_train_config as load",
    "grid": "from neckid.search.config_grid import load_grid_config as load",
    # configs/control: outer-loop configs, and identified laws (a top-level law: block).
    "control": "from neckid.control.outer_loop import load_outer_loop_config as _o\n"
               "from neckid.control.identify import load_identified_law as _i\n"
               "from neckid.configio import load_yaml as _y\n"
               "load = lambda p: (_i if 'law' in (_y(p) or {}) else _o)(p)",
    "demo": "from neckid.hardware.config import load_hardware_config as load",
}

_CHILD = """
import json, sys
from pathlib import Path
{before}
results = {{}}
for kind, path in json.loads(sys.argv[1]):
    ns = {{"Path": Path}}
    exec(LOADERS[kind], ns)
    try:
        cfg = ns["load"](path)
        results[path] = ["ok", getattr(getattr(cfg, "model", None), "kind", None)]
    except Exception as exc:  # reported to the parent, which fails the test
        results[path] = [type(exc).__name__, str(exc)]
print(json.dumps(results))
"""


def _config_files() -> list[tuple[str, str]]:
    files = sorted(configs_dir().glob("*/*.yaml"))
    return [(p.parent.name, str(p)) for p in files]


def test_every_config_folder_has_a_loader():
    kinds = {p.name for p in configs_dir().iterdir() if p.is_dir()}
    assert kinds == set(LOADERS), "a config folder without a schema loader in this test"
    assert len(_config_files()) >= 20


@pytest.mark.parametrize("before", ["", "import neckid.ik", "import neckid.models",
                                    "import neckid.cli.main",
                                    "import neckid.ik.hybrid, neckid.search.grid"])
def test_every_config_loads_in_a_fresh_process(before):
    code = "LOADERS = " + repr(LOADERS) + "\n" + _CHILD.format(before=before)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code, json.dumps(_config_files())],
                         capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    results = json.loads(out.stdout.strip().splitlines()[-1])
    failed = {p: r for p, r in results.items() if r[0] != "ok"}
    assert not failed
    assert len(results) == len(_config_files())
    hybrid = [r for p, r in results.items() if p.endswith("train/neckid-hybrid.yaml")]
    assert hybrid == [["ok", "hybrid"]]


# -- bad configs: one line with the file, the key path, the value and the rule ----------------
GOOD_TRAIN = {"name": "t", "model": {"kind": "mlp", "hidden": [5, 5, 5]}}
GOOD_GRID = {"name": "g", "engine": "fast-mlp", "grid": {"alpha": [0.0001]}}

BAD = [
    # (id, kind, content of the YAML file, key path, value as shown, rule fragment)
    ("unknown key", "train", {**GOOD_TRAIN, "trainer": {"epoch": 3}},
     "trainer.epoch", "3", "unknown key (allowed: "),
    ("wrong type", "necks", "NECK:length_m=[0.1]", "length_m", "[0.1]", "expected a number"),
    ("out of range", "twin", {"neck": "thesis-soft", "rod": {"poisson_ratio": 0.7}},
     "rod.poisson_ratio", "0.7", "less than or equal to 0.5"),
    ("1e-3 as a string", "train", "name: t\nmodel: {hidden: [5]}\ntrainer: {learning_rate: '1e-3'}\n",
     "trainer.learning_rate", "'1e-3'", "expected a number"),
    ("1e-3 as a string in twin", "twin", 'neck: thesis-soft\ncables: {play_m: "1e-3"}\n',
     "cables.play_m", "'1e-3'", "expected a number"),
    ("hybrid with MLP fields", "train",
     {"name": "h", "model": {"kind": "hybrid", "hidden": [32, 32], "activation": "tanh"}},
     "model.hidden", "[32, 32]", "unknown key (allowed: base, direction, kind, residual)"),
    ("unknown model kind", "train", {"name": "h", "model": {"kind": "cnn"}},
     "model.kind", "'cnn'", "expected one of 'mlp', 'hybrid'"),
    ("list item", "train", {"name": "t", "model": {"hidden": [5, 5, 0]}},
     "model.hidden[2]", "0", "greater than or equal to 1"),
    ("grid value", "grid", {**GOOD_GRID, "grid": {"alpha": [0.1, -1]}},
     "grid.alpha[1]", "-1", "greater than or equal to 0"),
    ("grid misspelt key", "grid", {**GOOD_GRID, "grid": {"alfa": [0.1]}},
     "grid.alfa", "[0.1]", "unknown key (allowed: activation, alpha,"),
    ("limits", "necks", "NECK:limits={payload_max_kg: -1}", "limits.payload_max_kg", "-1",
     "greater than 0"),
    ("removed twin duplicate", "twin", {"neck": "thesis-soft", "loads": {"max_payload_kg": 3}},
     "loads.max_payload_kg", "3", "unknown key"),
    ("trajectory", "trajectories", {"kind": "random", "n_poses": 0, "dwell_s": 1,
                                    "sample_rate_hz": 50}, "n_poses", "0", "greater than or equal to 1"),
]

LOAD = {"train": load_train_config, "necks": load_geometry, "grid": load_grid_config,
        "twin": load_twin_config, "trajectories": load_trajectory}


def _write(tmp_path: Path, kind: str, content) -> Path:
    path = tmp_path / kind / "bad.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(content, str) and content.startswith("NECK:"):
        # the thesis-soft preset with one line replaced: key=value in YAML flow style
        key, value = content[len("NECK:"):].split("=", 1)
        data = yaml.safe_load((configs_dir() / "necks" / "thesis-soft.yaml").read_text())
        data[key] = yaml.safe_load(value)
        content = data
    path.write_text(yaml.safe_dump(content, sort_keys=False) if not isinstance(content, str)
                    else content)
    return path


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_configs_are_refused_in_one_line(tmp_path, case):
    _, kind, content, key, value, rule = case
    path = _write(tmp_path, kind, content)
    with pytest.raises(ConfigError) as exc:
        LOAD[kind](path)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: "), msg
    assert f" {key} = {value}: " in msg or f": {key} = {value}: " in msg, msg
    assert rule in msg, msg
    assert "np.float64" not in msg and "Input should" not in msg


@pytest.mark.parametrize("kind", sorted(LOAD))
def test_an_empty_file_is_an_error_not_defaults(tmp_path, kind):
    path = _write(tmp_path, kind, "# only a comment\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: the file is empty"):
        LOAD[kind](path)


def test_a_twin_config_of_another_neck_is_refused(tmp_path):
    teo = configs_dir() / "twin" / "teo.yaml"
    with pytest.raises(ConfigError, match=r"teo\.yaml: twin config for neck 'teo' cannot drive "
                                          r"neck 'thesis-soft'"):
        load_twin_config(teo, neck="thesis-soft")
    from neckid.twin import VirtualNeck

    with pytest.raises(ConfigError, match="'teo' cannot drive neck 'thesis-soft'"):
        VirtualNeck("thesis-soft", load_twin_config(teo))
    # a preset file whose neck key disagrees with its name is refused by name too
    folder = tmp_path / "configs"
    (folder / "twin").mkdir(parents=True)
    (folder / "twin" / "spring.yaml").write_text(teo.read_text())
    os.environ["NECKID_CONFIGS"] = str(folder)
    try:
        with pytest.raises(ConfigError, match="neck 'teo' cannot drive neck 'spring'"):
            load_twin_config("spring")
    finally:
        del os.environ["NECKID_CONFIGS"]
    nameless = _write(tmp_path, "twin", {"rod": {"n_segments": 8}})
    with pytest.raises(ConfigError, match="neck: a required key is missing"):
        load_twin_config(nameless)


def test_the_twin_reads_its_limits_from_the_neck():
    cfg = load_twin_config("spring")
    assert not hasattr(cfg.loads, "max_payload_kg") and not hasattr(cfg.drive, "position_limit_rad")
    assert load_geometry(configs_dir() / "necks" / "spring.yaml").limits.payload_max_kg == 1.5
    from neckid.errors import InputError
    from neckid.twin import VirtualNeck

    neck = VirtualNeck("spring", cfg.ideal())
    with pytest.raises(InputError, match="1.5"):
        neck.settle([0.0, 0.0, 0.0], payload_kg=2.0)


# -- YAML numbers -----------------------------------------------------------------------------
@pytest.mark.parametrize("text, value", [
    ("1e-3", 0.001), ("2E5", 2e5), ("-1.5e+3", -1500.0), ("1.0e-3", 0.001), ("3", 3),
    ("0.5", 0.5), (".5", 0.5), ("1_000.5", 1000.5), (".inf", float("inf")), ("'1e-3'", "1e-3"),
    ("1e", "1e"), ("e3", "e3"),
])
def test_yaml_numbers_are_numbers(text, value):
    got = yaml.load(f"x: {text}", Loader=ConfigLoader)["x"]
    assert got == value and type(got) is type(value)
    # the stock SafeLoader is left alone (YAML 1.1 reads 1e-3 as a string)
    assert yaml.safe_load("x: 1e-3")["x"] == "1e-3"


def test_unquoted_1e_3_loads_as_a_float_in_train_and_twin_configs(tmp_path):
    train = tmp_path / "train.yaml"
    train.write_text("name: t\nmodel: {hidden: [5]}\ntrainer: {learning_rate: 1e-3, min_lr: 1e-7}\n")
    cfg = load_train_config(train)
    assert cfg.trainer.learning_rate == 0.001 and type(cfg.trainer.learning_rate) is float
    assert cfg.trainer.min_lr == 1e-7
    twin = tmp_path / "twin.yaml"
    twin.write_text("neck: thesis-soft\ncables: {play_m: 2e-4}\nsolver: {tol: 1e-9}\n")
    tc = load_twin_config(twin)
    assert tc.cables.play_m == 2e-4 and tc.solver.tol == 1e-9
    assert isinstance(load_yaml(twin)["cables"]["play_m"], float)


# -- schema round trips and overrides ---------------------------------------------------------
def test_shipped_configs_round_trip_through_to_dict():
    for path in sorted((configs_dir() / "train").glob("*.yaml")):
        cfg = load_train_config(path)
        assert TrainConfig.__name__ and type(cfg) is TrainConfig
        from neckid.models.config_train import train_config_from_dict

        assert train_config_from_dict(yaml.safe_load(yaml.safe_dump(cfg.to_dict()))) == cfg
    for path in sorted((configs_dir() / "grid").glob("*.yaml")):
        cfg = load_grid_config(path)
        from neckid.search.config_grid import grid_config_from_dict

        assert grid_config_from_dict(cfg.to_dict()) == cfg and type(cfg) is GridConfig
    for path in sorted((configs_dir() / "twin").glob("*.yaml")):
        cfg = load_twin_config(path)
        from neckid.twin import twin_config_from_dict

        assert twin_config_from_dict(cfg.to_dict()) == cfg and type(cfg) is TwinConfig


def test_replace_validates_like_a_file():
    import dataclasses

    g = load_geometry(configs_dir() / "necks" / "teo.yaml")
    with pytest.raises(ConfigError, match=r"length_m = -1\.0: must be greater than 0"):
        dataclasses.replace(g, length_m=-1.0)
    with pytest.raises(ConfigError, match=r"cables\.play_m = -1: must be greater than or equal to 0"):
        TwinConfig().replace(cables={"play_m": -1})


def _parse(argv):
    from neckid.cli.main import build_parser

    return build_parser().parse_args(argv)


def test_override_flags_come_from_the_schema(tmp_path):
    from neckid.cli.main import UsageError
    from neckid.cli.overrides import apply_args

    args = _parse(["train", "--config", "c.yaml", "--data", "d", "--out", "o", "--epochs", "7",
                   "--seed", "3"])
    hybrid = load_train_config(configs_dir() / "train" / "neckid-hybrid.yaml")
    mlp = load_train_config(configs_dir() / "train" / "neckid-best.yaml")
    h, m = apply_args(hybrid, args), apply_args(mlp, args)
    assert (m.trainer.epochs, m.trainer.seed) == (7, 3)
    assert (h.model.residual.epochs, h.trainer.seed) == (7, 3)  # the hybrid's network epochs
    with pytest.raises(UsageError, match="--epochs=0: out of range, must be >= 1"):
        _parse(["train", "--config", "c", "--data", "d", "--out", "o", "--epochs", "0"])
    with pytest.raises(UsageError, match="--seed='x': wrong type, expected an integer"):
        _parse(["train", "--config", "c", "--data", "d", "--out", "o", "--seed", "x"])
    g = _parse(["grid", "--config", "c", "--data", "d", "--out", "o", "--engine", "sklearn-mlp",
                "--backend", "dask", "--n-jobs", "2", "--address", "tcp://h:1"])
    cfg = apply_args(load_grid_config(configs_dir() / "grid" / "neckid-mlp.yaml"), g)
    assert cfg.engine == "sklearn-mlp"
    assert (cfg.runner.backend, cfg.runner.n_jobs, cfg.runner.address) == ("dask", 2, "tcp://h:1")
    with pytest.raises(UsageError, match="invalid choice"):
        _parse(["grid", "--config", "c", "--data", "d", "--out", "o", "--engine", "keras"])
    # A field-level rule of the schema (n_jobs != 0) is checked by the flag itself ...
    with pytest.raises(UsageError, match="--n-jobs=0: out of range"):
        _parse(["grid", "--config", "c", "--data", "d", "--out", "o", "--n-jobs", "0"])
    # ... and by the schema when a config file says it.
    bad = tmp_path / "zero.yaml"
    data = yaml.safe_load((configs_dir() / "grid" / "neckid-mlp.yaml").read_text())
    data.setdefault("runner", {})["n_jobs"] = 0
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"runner\.n_jobs = 0"):
        load_grid_config(bad)
