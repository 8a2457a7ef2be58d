"""``neckid bench io`` runs end to end on a tiny log (no timing assertions)."""

from neckid.cli.main import main


def test_bench_io_runs_and_cross_checks(capsys):
    assert main(["bench", "io", "--minutes", "0.05", "--json"]) == 0
    out = capsys.readouterr().out
    assert '"baseline_reads_neckid_file": true' in out
    assert '"dataset_samples"' in out
