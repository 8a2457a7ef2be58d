"""PNG plots of a tuned loop, in the spirit of thesis Figures 6.2 and 6.3.

:func:`bode_figure`: open-loop Bode diagrams of the plant alone (Figure 6.2,
left), of the plant with the FOPI (Figure 6.3, left) and with the integer PI
tuned to the same crossover and margin; the discrete FOPI at the control
period is drawn over the continuous one. :func:`step_figure`: the closed-loop
unit-step responses of the discrete loop for plant gains 0.5x to 2x (Figure 6.3,
right), FOPI beside PI on shared axes, with each family's overshoot spread.

matplotlib (Agg) is imported here only, so the control package stays numpy/scipy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from neckid.control.fopid import FOPI
from neckid.control.lti import LinearPlant
from neckid.control.simulate import PLANT_GAINS, overshoot_percent, simulate_discrete_loop
from neckid.control.tuning import FOPITuning, fopi_response
from neckid.units import RAD2DEG

__all__ = ["bode_figure", "step_figure", "step_families"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _unwrapped_phase_deg(h: np.ndarray) -> np.ndarray:
    return np.unwrap(np.angle(h)) * RAD2DEG


def bode_figure(plant: LinearPlant, fopi: FOPITuning, pi: FOPITuning | None, path: str | Path,
                dt_s: float | None = None, form: str = "gl") -> Path:
    """Write the open-loop Bode diagrams to ``path`` (PNG); returns the path."""
    plt = _pyplot()
    wc = fopi.wc_rad_s
    hi = wc * 100.0 if dt_s is None else min(wc * 100.0, 0.99 * np.pi / dt_s)
    w = np.logspace(np.log10(wc / 100.0), np.log10(hi), 600)
    g = plant.response(w)
    curves = [("plant G", g, dict(color="0.5", ls=":")),
              (f"FOPI: {fopi.kp:.4g} + {fopi.ki:.4g} s^-{fopi.lam:.4g}",
               fopi_response(w, fopi.kp, fopi.ki, fopi.lam) * g, dict(color="C0"))]
    if pi is not None:
        curves.append((f"PI: {pi.kp:.4g} + {pi.ki:.4g} / s", fopi_response(w, pi.kp, pi.ki, 1.0) * g,
                       dict(color="C3", ls="--")))
    if dt_s is not None:
        ctrl = FOPI(fopi.kp, fopi.ki, fopi.lam, dt_s, form=form, omega_rad_s=wc)
        curves.append((f"FOPI discrete ({form}, {dt_s * 1e3:g} ms)", ctrl.frequency_response(w) * g,
                       dict(color="C1", ls="-.")))
    fig, (ax_m, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    for label, h, style in curves:
        ax_m.semilogx(w, 20.0 * np.log10(np.abs(h)), label=label, **style)
        ax_p.semilogx(w, _unwrapped_phase_deg(h), **style)
    for ax in (ax_m, ax_p):
        ax.axvline(wc, color="k", lw=0.6)
        ax.grid(True, which="both", lw=0.3)
    ax_m.axhline(0.0, color="k", lw=0.6)
    ax_p.axhline(-180.0 + fopi.pm_deg, color="k", lw=0.6, ls="--")
    ax_m.set_ylabel("magnitude (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (rad/s)")
    m = fopi.margins
    ax_m.set_title(f"open loop: crossover {m.crossover_rad_s:.4g} rad/s, phase margin "
                   f"{m.phase_margin_deg:.4g} deg, slope {m.phase_slope_rad_per_rad_s:.2g} rad/(rad/s)",
                   fontsize=9)
    ax_m.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)
    return Path(path)


def step_families(plant: LinearPlant, tunings: Sequence[FOPITuning], dt_s: float, t_end_s: float,
                  form: str = "gl", gains: Sequence[float] = PLANT_GAINS) -> list[list]:
    """Discrete-loop step responses of each tuning for each plant gain: [[StepResponse, ...], ...]."""
    from tqdm import tqdm

    out = []
    bar = tqdm(total=len(tunings) * len(gains), desc="step responses", unit="loop", disable=None)
    for tun in tunings:
        fam = []
        for g in gains:
            bar.update(1)
            ctrl = FOPI(tun.kp, tun.ki, tun.lam, dt_s, form=form, omega_rad_s=tun.wc_rad_s)
            fam.append(simulate_discrete_loop(plant.scaled(g), ctrl.update, t_end_s, dt_s))
        out.append(fam)
    bar.close()
    return out


def step_figure(plant: LinearPlant, fopi: FOPITuning, pi: FOPITuning, path: str | Path, dt_s: float,
                t_end_s: float, form: str = "gl", gains: Sequence[float] = PLANT_GAINS) -> dict:
    """Write the step responses for each plant gain to ``path`` (PNG); returns the overshoots."""
    plt = _pyplot()
    families = step_families(plant, [fopi, pi], dt_s, t_end_s, form, gains)
    fig, axes = plt.subplots(1, 2, sharex=True, sharey=True, figsize=(10, 4))
    summary = {}
    for ax, name, tun, fam in zip(axes, ("FOPI", "PI"), (fopi, pi), families):
        ov = [overshoot_percent(r.output) for r in fam]
        for g, r, o in zip(gains, fam, ov):
            ax.plot(r.time_s, r.output, label=f"{g:g} x G (overshoot {o:.1f} %)")
        ax.axhline(1.0, color="k", lw=0.6)
        ax.grid(True, lw=0.3)
        ax.set_xlabel("time (s)")
        spread = max(ov) - min(ov)
        ax.set_title(f"{name} (lambda {tun.lam:.3g}): overshoot spread {spread:.2f} points", fontsize=9)
        ax.legend(fontsize=7)
        summary[name.lower()] = {"overshoot_percent": ov, "spread_points": spread}
    axes[0].set_ylabel("output / setpoint (unit step)")
    fig.suptitle(f"closed-loop steps, discrete {form} controller at {dt_s * 1e3:g} ms, "
                 f"wc {fopi.wc_rad_s:g} rad/s, pm {fopi.pm_deg:g} deg", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)
    summary["gains"] = list(gains)
    return summary
