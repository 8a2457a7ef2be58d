"""Fractional-order control (thesis Sections 6.1 to 6.4.1): discrete s^-lambda,
FOPI / FOPID blocks, Monje's tuning, closed-loop simulation and the outer IMU loop
(Figure 6.11).

Layer 3: numpy and scipy only; plots (matplotlib) are imported where they are drawn.
"""

from neckid.control.fopid import FOPI, FOPID, THESIS_SI_GAIN_FACTOR, PositionFOPI, PositionFOPIConfig
from neckid.control.fractional import (FORMS, FractionalIntegrator, GLDerivative, OustaloupDerivative,
                                       gl_memory_length, gl_truncation_bound, gl_weights, oustaloup_sos,
                                       oustaloup_zpk)
from neckid.control.lti import THESIS_MOTOR_PLANT, LinearPlant
from neckid.control.outer_loop import (THESIS_OUTER_LOOP, OuterLoop, OuterLoopConfig, PoseRun,
                                       load_outer_loop_config)
from neckid.control.simulate import (PLANT_GAINS, StepResponse, continuous_step, overshoot_percent,
                                     simulate_discrete_loop)
from neckid.control.tuning import (THESIS_EQ_6_4, FOPITuning, LoopMargins, fopi_response, loop_margins,
                                   loop_residuals, tune_fopi, tune_pi)

__all__ = [
    "FOPI", "FOPID", "PositionFOPI", "PositionFOPIConfig", "THESIS_SI_GAIN_FACTOR",
    "FORMS", "FractionalIntegrator", "GLDerivative", "OustaloupDerivative", "gl_memory_length",
    "gl_truncation_bound", "gl_weights", "oustaloup_sos", "oustaloup_zpk",
    "LinearPlant", "THESIS_MOTOR_PLANT",
    "OuterLoop", "OuterLoopConfig", "PoseRun", "THESIS_OUTER_LOOP", "load_outer_loop_config",
    "PLANT_GAINS", "StepResponse", "continuous_step", "overshoot_percent", "simulate_discrete_loop",
    "THESIS_EQ_6_4", "FOPITuning", "LoopMargins", "fopi_response", "loop_margins", "loop_residuals",
    "tune_fopi", "tune_pi",
]
