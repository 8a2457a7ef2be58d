"""``neckid demo`` refuses bad input like every command."""

from .conftest import assert_user_error


def test_demo_cli_bad_input(neckid_cli, tmp_path):
    assert_user_error(neckid_cli("demo", "--out", tmp_path / "x", "--eval-poses", 0), "--eval-poses=0", "out of range", ">= 1")
    assert_user_error(neckid_cli("demo", "--out", tmp_path / "x", "--neck", "giraffe"), "giraffe")
    assert_user_error(neckid_cli("demo", "--out", tmp_path / "x", "--train-config", "nope"), "nope")


def test_demo_cli_refuses_bad_study_settings(neckid_cli, tmp_path):
    out = tmp_path / "x"
    assert_user_error(neckid_cli("demo", "--out", out, "--payload", "0,5"), "payload 5 kg", "limit 3")
    assert_user_error(neckid_cli("demo", "--out", out, "--loop-config", "nope"), "nope", "outer-loop-twin")
    assert_user_error(neckid_cli("demo", "--out", out, "--bus-config", "nope.yaml"), "nope.yaml")
    assert_user_error(neckid_cli("demo", "--out", out, "--workers", 0), "--workers=0", "out of range")
    assert_user_error(neckid_cli("demo", "--out", out, "--collect-orientation-step", 3),
                      "--collect-orientation-step=3", "out of range")
    assert_user_error(neckid_cli("demo", "--out", out, "--train-config", "neckid-best", "neckid-best"),
                      "twice")
    assert not out.exists()
