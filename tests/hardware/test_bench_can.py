"""``neckid bench can`` runs and reports its figures (no timing assertions: the numbers
depend on the machine)."""

import argparse


def test_bench_can_smoke():
    from neckid.bench import can as bench

    # A generous heartbeat timeout: on the wall clock a busy test machine must not pass for a lost drive.
    args = argparse.Namespace(neck="thesis-soft", rate=100.0, baseline_rate=50.0, seconds=0.2,
                              heartbeat_timeout=1.0, json=True)
    figures = bench.run(args)
    for run in (figures["baseline"], figures["run"]):
        assert run["setpoints"] == round(0.2 * run["rate_hz"])
        assert 0.0 <= run["on_time_share"] <= 1.0
        assert run["sustained_rate_hz"] > 0 and run["ik_to_frame_p99_ms"] > 0
    assert set(figures["meets"]) == set(figures["targets"])
