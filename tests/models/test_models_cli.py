"""``neckid train`` and ``neckid export`` end to end, and their errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from models_helpers import make_dataset

from neckid.cli.main import main
from neckid.ik import LearnedIK, load_model
from neckid.models.config_train import load_train_config

CONFIG = {
    "name": "cli-test", "description": "tiny",
    "model": {"kind": "mlp", "hidden": [8, 8], "activation": "tanh",
              "orientation_encoding": "sincos"},
    "trainer": {"epochs": 30, "batch_size": "full", "learning_rate": 0.01, "seed": 0,
                "checkpoint_every": 10},
}


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    make_dataset(inclinations=range(5, 40, 10), orientation_step=30).save(root / "data")
    (root / "cfg.yaml").write_text(yaml.safe_dump(CONFIG))
    return root


def test_train_then_export(setup, capsys):
    root = setup
    rc = main(["train", "--config", str(root / "cfg.yaml"), "--data", str(root / "data"),
               "--out", str(root / "run"), "--epochs", "20", "--seed", "2", "--json",
               "--no-progress"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    summary = json.loads(out.out)
    run = root / "run"
    for name in ("config.yaml", "run.json", "history.csv", "loss.png", "model/config.json",
                 "checkpoint/checkpoint.json"):
        assert (run / name).is_file(), name
    assert (run / "loss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    resolved = load_train_config(run / "config.yaml")
    assert resolved.trainer.epochs == 20 and resolved.trainer.seed == 2
    assert summary["metrics"]["epochs_run"] == 20 and summary["neck"] == "thesis-soft"
    assert len((run / "history.csv").read_text().splitlines()) == 21
    ik = load_model(run / "model")
    assert isinstance(ik, LearnedIK)

    rc = main(["export", "--run", str(run), "--out", str(root / "exported"), "--json"])
    exp = json.loads(capsys.readouterr().out)
    assert rc == 0 and exp["source"] == "run" and exp["checksum"] == ik.model_id
    # the checkpoint alone (an interrupted run) also exports, to the same weights
    rc = main(["export", "--run", str(run / "checkpoint"), "--out", str(root / "from-ck"), "--json"])
    assert rc == 0, capsys.readouterr().err
    ik_ck = LearnedIK.load(root / "from-ck")
    np.testing.assert_allclose(ik_ck.motor_angles([10.0, 30.0], [0.0, 200.0]),
                               ik.motor_angles([10.0, 30.0], [0.0, 200.0]), atol=1e-12)


def test_export_onnx_matches_learned_ik(setup, capsys):
    ort = pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    root = setup
    if not (root / "run" / "model").exists():
        main(["train", "--config", str(root / "cfg.yaml"), "--data", str(root / "data"),
              "--out", str(root / "run"), "--no-progress"])
    rc = main(["export", "--run", str(root / "run" / "model"), "--out", str(root / "onnx"), "--onnx"])
    assert rc == 0, capsys.readouterr().err
    sess = ort.InferenceSession(str(root / "onnx" / "model.onnx"), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(0)
    x = np.stack([rng.uniform(0, 40, 500), rng.uniform(-360, 720, 500)], axis=1)
    got = sess.run(None, {"inputs": x.astype(np.float32)})[0]
    ref = LearnedIK.load(root / "onnx").motor_angles(x[:, 0], x[:, 1])
    np.testing.assert_allclose(got, ref, atol=2e-5)


@pytest.mark.parametrize("argv,needle", [
    (["train", "--config", "missing.yaml", "--data", "d", "--out", "o"], "no such file"),
    (["train", "--config", "CFG", "--data", "nowhere", "--out", "o"], "missing"),
    (["train", "--config", "CFG", "--data", "DATA", "--out", "o", "--epochs", "0"], "--epochs=0"),
    (["train", "--config", "CFG", "--data", "DATA", "--out", "o", "--neck", "teo"], "is for neck"),
    (["export", "--run", "nowhere", "--out", "o"], "neither a model folder"),
    (["train", "--config", "CFG"], "required"),
])
def test_bad_input_exits_2_with_one_line(setup, capsys, tmp_path, argv, needle):
    argv = [a.replace("CFG", str(setup / "cfg.yaml")).replace("DATA", str(setup / "data"))
            for a in argv]
    argv = [str(tmp_path / a) if a in ("o", "d", "nowhere", "missing.yaml") else a for a in argv]
    rc = main(argv)
    out = capsys.readouterr()
    assert rc == 2 and out.out == ""
    assert len(out.err.strip().splitlines()) == 1 and needle in out.err, out.err


@pytest.mark.parametrize("cmd", ["train", "export"])
def test_help_has_full_examples(cmd, capsys):
    with pytest.raises(SystemExit):
        main([cmd, "--help"])
    text = capsys.readouterr().out
    assert f"neckid {cmd} --" in text and "--out" in text


def test_train_resume_says_where_it_resumed_and_refuses_what_cannot_continue(setup, capsys):
    import dataclasses

    from neckid.models import trainer as trainer_mod

    root = setup
    cfg, data, out = str(root / "cfg.yaml"), str(root / "data"), root / "resumed"
    base = ["train", "--config", cfg, "--data", data, "--out", str(out), "--no-progress"]
    # no checkpoint yet: refused, nothing written
    assert main(base + ["--resume"]) == 2
    err = capsys.readouterr()
    assert "no checkpoint" in err.err and err.out == "" and not out.exists()
    # an interrupted run: Ctrl-C at epoch 13 leaves a checkpoint of epoch 13
    real = trainer_mod.fit_tensors

    def interrupted(*a, **kw):
        def hook(rec):
            if rec["epoch"] == 13:
                raise KeyboardInterrupt
        return real(*a, on_epoch=hook, **kw)

    trainer_mod.fit_tensors = interrupted
    try:
        rc = main(base)
    finally:
        trainer_mod.fit_tensors = real
    err = capsys.readouterr()
    assert rc == 130 and err.out == ""
    assert err.err.strip() == (f"neckid: interrupted (checkpoint of epoch 13 in {out / 'checkpoint'}; "
                               f"continue with --resume)")
    assert json.loads((out / "checkpoint" / "checkpoint.json").read_text())["epoch"] == 13
    # another config is refused and leaves the run's config.yaml as it was
    before = (out / "config.yaml").read_text()
    assert main(base + ["--resume", "--seed", "5"]) == 2
    err = capsys.readouterr()
    assert "different config (trainer.seed: saved 0, now 5)" in err.err and err.out == ""
    assert (out / "config.yaml").read_text() == before
    # so is another dataset
    other = root / "data-other"
    make_dataset(inclinations=range(5, 40, 10), orientation_step=45).save(other)
    assert main(["train", "--config", cfg, "--data", str(other), "--out", str(out),
                 "--no-progress", "--resume"]) == 2
    assert "another dataset" in capsys.readouterr().err
    # the same config and data resume where the interrupt left off
    assert main(base + ["--resume"]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0] == "resumed from epoch 13"
    assert json.loads((out / "run.json").read_text())["metrics"]["epochs_run"] == 30
    assert dataclasses.is_dataclass(load_train_config(out / "config.yaml"))
