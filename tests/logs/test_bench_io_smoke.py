"""``neckid bench io`` runs end to end on a tiny log (no timing assertions)."""

import json

from neckid.cli.main import main


def test_bench_io_runs_and_cross_checks(capsys):
    assert main(["bench", "io", "--minutes", "0.05", "--json"]) == 0
    captured = capsys.readouterr()
    figures = json.loads(captured.out)      # stdout is the JSON alone: the table went to stderr
    assert figures["baseline_reads_neckid_file"] is True
    assert figures["dataset_samples"] > 0
