"""``neckid fopi``: tune a fractional-order PI (Monje's method), plot its Bode diagram and steps."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from neckid.cli.common import add_command, emit_json, finite_float
from neckid.errors import InputError

__all__ = ["register", "tune_from_args"]

PLANT_HELP = """The plant G(s) = num(s)/den(s) exp(-delay s) is given by its coefficients in
descending powers of s, as in scipy.signal and MATLAB: the thesis's motor plant
54.89/(s + 54.89) * 6/s (Section 6.1) is --num 329.34 --den 1 54.89 0."""

DESCRIPTION = f"""Fractional-order PI control C(s) = kp + ki s^-lambda (thesis Section 6.1).

{PLANT_HELP}

examples:
  neckid fopi tune --num 329.34 --den 1 54.89 0 --wc 12 --pm 60
  neckid fopi bode --num 329.34 --den 1 54.89 0 --wc 12 --pm 60 --out bode.png
  neckid fopi step --num 329.34 --den 1 54.89 0 --wc 12 --pm 60 --out step.png"""

TUNE = f"""Solve kp, ki and lambda (Monje's method) so that the open loop C G crosses 0 dB
at --wc rad/s with a phase margin of --pm deg and a flat phase there
(iso-damping: the overshoot hardly changes with the plant gain). Prints the
gains and the margins actually met (measured on the loop), and the integer PI
tuned to the same crossover and margin for comparison.

{PLANT_HELP}

examples:
  neckid fopi tune --num 329.34 --den 1 54.89 0 --wc 12 --pm 60
  neckid fopi tune --num 329.34 --den 1 54.89 0 --wc 12 --pm 60 --json
  neckid fopi tune --num 329.34 --den 1 54.89 0 --wc 12 --pm 60 --delay 0.0005

Bad input (a den of lower degree than num, wc <= 0, pm outside (0, 180), a
value that is not a number, specifications no FOPI meets) exits with status 2
and one line on stderr."""

BODE = f"""Tune as 'fopi tune' and write the open-loop Bode diagrams (PNG) of the plant,
the plant with the FOPI, its discrete version at --dt, and the integer PI (as in
thesis Figures 6.2 and 6.3, left). An existing --out file is kept unless --force.

{PLANT_HELP}

examples:
  neckid fopi bode --num 329.34 --den 1 54.89 0 --wc 12 --pm 60 --out bode.png
  neckid fopi bode --num 329.34 --den 1 54.89 0 --wc 12 --pm 60 --dt 0.01 --form oustaloup --out bode.png --force"""

STEP = f"""Tune as 'fopi tune' and write the closed-loop unit-step responses (PNG) of the
discrete loop (controller at --dt, plant held between samples) for plant gains
0.5x, 0.75x, 1x, 1.5x and 2x, FOPI beside the integer PI (as in thesis Figure
6.3, right). --json prints the overshoots. An existing --out file is kept unless --force.

{PLANT_HELP}

examples:
  neckid fopi step --num 329.34 --den 1 54.89 0 --wc 12 --pm 60 --out step.png
  neckid fopi step --num 329.34 --den 1 54.89 0 --wc 12 --pm 60 --form oustaloup --duration 3 --out step.png --json"""


def tune_from_args(args: argparse.Namespace):
    """The plant and the FOPI and PI tunings the arguments ask for."""
    from neckid.control import LinearPlant, tune_fopi, tune_pi

    plant = LinearPlant(tuple(args.num), tuple(args.den), args.delay)
    return plant, tune_fopi(plant, args.wc, args.pm), tune_pi(plant, args.wc, args.pm)


def _out_path(text: str, force: bool) -> Path:
    """Where a plot goes: a .png path; an existing file is refused unless ``force``.

    (The project's shared output-folder guard covers folders; a single plot file
    only needs this check.)"""
    path = Path(text)
    if path.suffix.lower() != ".png":
        raise InputError(f"--out {text}: must name a .png file")
    if path.is_dir():
        raise InputError(f"--out {text}: is a folder, not a file")
    if path.exists() and not force:
        raise InputError(f"--out {text}: exists; pass --force to replace it")
    if not path.parent.is_dir():
        raise InputError(f"--out {text}: the folder {str(path.parent)!r} does not exist")
    return path


def _write_atomically(path: Path, draw) -> None:
    """Draw into a temporary file beside ``path`` and rename it into place."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.png")
    try:
        draw(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _check_dt(dt: float) -> float:
    if not dt > 0.0 or dt > 1.0:
        raise InputError(f"--dt {dt}: the control period must lie in (0, 1] s")
    return dt


def _tune(args: argparse.Namespace) -> int:
    _, fopi, pi = tune_from_args(args)
    if args.json:
        emit_json({"fopi": fopi.as_dict(), "pi": pi.as_dict()})
        return 0
    print(f"FOPI  C(s) = {fopi.kp:.7f} + {fopi.ki:.7f} s^-{fopi.lam:.7f}")
    print(_margins_line(fopi.margins))
    print(f"PI    C(s) = {pi.kp:.7f} + {pi.ki:.7f} / s")
    print(_margins_line(pi.margins))
    return 0


def _margins_line(m) -> str:
    gm = ("infinite (the phase stays above -180 deg)" if m.gain_margin_db == float("inf")
          else f"{m.gain_margin_db:.4g} dB at {m.phase_crossover_rad_s:.4g} rad/s")
    return (f"  crossover {m.crossover_rad_s:.6f} rad/s, phase margin {m.phase_margin_deg:.6f} deg, "
            f"phase slope {m.phase_slope_rad_per_rad_s:.3g} rad/(rad/s), gain margin {gm}")


def _bode(args: argparse.Namespace) -> int:
    from neckid.control.plots import bode_figure

    out = _out_path(args.out, args.force)
    plant, fopi, pi = tune_from_args(args)
    dt = _check_dt(args.dt)
    _write_atomically(out, lambda p: bode_figure(plant, fopi, pi, p, dt_s=dt, form=args.form))
    print(f"wrote {out}")
    return 0


def _step(args: argparse.Namespace) -> int:
    from neckid.control.plots import step_figure

    out = _out_path(args.out, args.force)
    plant, fopi, pi = tune_from_args(args)
    dt = _check_dt(args.dt)
    duration = args.duration if args.duration is not None else 30.0 / args.wc
    if not 0.0 < duration <= 600.0 or duration < 10 * dt:
        raise InputError(f"--duration {duration}: must lie in [10 dt, 600] s")
    summary = {}

    def draw(p):
        summary.update(step_figure(plant, fopi, pi, p, dt, duration, form=args.form))

    _write_atomically(out, draw)
    if args.json:
        emit_json({"out": str(out), **summary})
    else:
        for name in ("fopi", "pi"):
            s = summary[name]
            print(f"{name.upper():4s} overshoot {', '.join(f'{o:.2f}' for o in s['overshoot_percent'])} % "
                  f"for gains {', '.join(f'{g:g}' for g in summary['gains'])}: spread {s['spread_points']:.2f} points")
        print(f"wrote {out}")
    return 0


def _plant_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--num", nargs="+", required=True, type=finite_float("num"), metavar="B",
                   help="numerator coefficients, descending powers of s")
    p.add_argument("--den", nargs="+", required=True, type=finite_float("den"), metavar="A",
                   help="denominator coefficients, descending powers of s")
    p.add_argument("--wc", required=True, type=finite_float("wc_rad_s"), metavar="RAD_S",
                   help="gain crossover frequency, rad/s")
    p.add_argument("--pm", required=True, type=finite_float("pm_deg"), metavar="DEG",
                   help="phase margin, deg, in (0, 180)")
    p.add_argument("--delay", type=finite_float("delay_s"), default=0.0, metavar="S",
                   help="plant time delay, s (default 0)")


def _plot_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="FILE.png", help="the PNG to write")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.add_argument("--dt", type=finite_float("dt_s"), default=0.001, metavar="S",
                   help="control period of the discrete controller, s (default 0.001)")
    p.add_argument("--form", choices=("gl", "oustaloup"), default="gl",
                   help="discrete s^-lambda: Grunwald-Letnikov or Oustaloup (default gl)")


def register(sub) -> None:
    parser = add_command(sub, "fopi", help="fractional-order PI: tune, Bode, steps", description=DESCRIPTION)
    inner = parser.add_subparsers(dest="fopi_command", metavar="ACTION", parser_class=type(parser))
    t = add_command(inner, "tune", help="solve kp, ki, lambda for wc, pm and a flat phase", description=TUNE)
    _plant_arguments(t)
    t.add_argument("--json", action="store_true", help="print JSON")
    t.set_defaults(func=_tune)
    b = add_command(inner, "bode", help="open-loop Bode diagrams (PNG)", description=BODE)
    _plant_arguments(b)
    _plot_arguments(b)
    b.set_defaults(func=_bode)
    s = add_command(inner, "step", help="closed-loop steps for plant gains 0.5x..2x (PNG)", description=STEP)
    _plant_arguments(s)
    _plot_arguments(s)
    s.add_argument("--duration", type=finite_float("duration_s"), metavar="S",
                   help="simulated time, s (default 30 / wc)")
    s.add_argument("--json", action="store_true", help="print the overshoots as JSON")
    s.set_defaults(func=_step)
    parser.set_defaults(func=lambda args: (parser.print_help(sys.stderr), 2)[1])
