"""``neckid demo`` refuses bad input like every command."""

from .conftest import assert_user_error


def test_demo_cli_bad_input(neckid_cli, tmp_path):
    assert_user_error(neckid_cli("demo", "--out", tmp_path / "x", "--eval-poses", 0), "--eval-poses=0", "out of range", ">= 1")
    assert_user_error(neckid_cli("demo", "--out", tmp_path / "x", "--neck", "giraffe"), "giraffe")
    assert_user_error(neckid_cli("demo", "--out", tmp_path / "x", "--train-config", "nope"), "nope")
