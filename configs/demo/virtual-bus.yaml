# The simulated iPOS drives' bus for `neckid demo` (keys of neckid.hardware.config.HardwareConfig;
# the rest keep their defaults). SYNC every 20 ms, the TEO neck's period: the 50 Hz
# recording of the collection grid is one sample per SYNC, and the lock-step
# simulation of the bus costs half of what it does at the default 10 ms.
hardware:
  sync_period_s: 0.02
