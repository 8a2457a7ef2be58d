"""Comparison reports: a table of errors, time and size, and thesis-style plots."""

from neckid.report.compare import (
    compare_runs,
    comparison_table,
    evaluate_ik,
    plot_loss_curves,
    plot_motor_angles_over_grid,
)

__all__ = ["compare_runs", "comparison_table", "evaluate_ik", "plot_loss_curves",
           "plot_motor_angles_over_grid"]
