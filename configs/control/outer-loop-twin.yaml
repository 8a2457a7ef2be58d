# The outer IMU loop (thesis Figure 6.11, Section 6.4.1) tuned for the virtual neck:
# the FOPI C(s) = kp + ki s^-lambda on the tilt-vector error, keys of
# neckid.control.outer_loop.OuterLoopConfig.
#
# Why not the thesis's gains (kp 2.99, ki 22.744, lambda 0.9, crossover 20 rad/s)?
# They were tuned for the thesis neck's IMU. The virtual neck's IMU filter lags about
# 0.5 s (Figure 5.4: about 2 s to settle), and with them the loop limit-cycles on the
# twin whatever the IK: `make demo`'s four poses with the workspace-bounded loop settle
# 0 of 8 times for neckid-best at 0 and 1 kg (mean error 5.2 deg, period 0.1 s), and 1 of
# 4 for the analytical IK at 0 kg with a 0.04 s period (mean 4.1 deg; on one pose the
# limit cycle swings a motor past its 8 rad limit). kp 1, ki 2 keeps the loop's
# bandwidth (about 2 rad/s) well below the filter's corner, so every model settles
# (tests/pipeline/test_evaluate_closed_loop.py uses the same gains).
#
# period_s 0.1: ten corrections a second are thirty times the loop's bandwidth, and a
# whole number of SYNC periods at 10 ms and at 20 ms (configs/demo/virtual-bus.yaml); each
# correction is an IK call and a set-point on the bus, so a shorter period only costs.
kp: 1.0
ki: 2.0
lam: 0.9
period_s: 0.1
engage_after_s: 1.0        # the IMU's lag: the error during the move is mostly the sensor's
correction_max_deg: null   # the workspace bounds the correction (neckid.control.outer_loop)
settle_tolerance_deg: 0.2
settle_hold_s: 0.5
timeout_s: 20.0           # the fractional integral (lambda 0.9) closes the last tenths of a degree slowly: up to 11 s
