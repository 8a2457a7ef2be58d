# The simulated iPOS drives' bus for `neckid demo` (keys of neckid.hardware.config.HardwareConfig;
# the rest keep their defaults). SYNC every 20 ms, the TEO neck's period: the 50 Hz
# recording of the collection grid is one sample per SYNC, and the lock-step
# simulation of the bus costs half of what it does at the default 10 ms.
# pdo_timeout_s: in lock-step the simulated drives answer each SYNC from their own
# thread; on a loaded machine (the demo's evaluation runs two processes side by side,
# often next to other work) that thread can wait seconds for a core, and a 2 s wait
# passed for a silent drive. The lock-step clock is the SYNC count, so a longer wait
# changes no number; a drive that never answers still faults, after 30 s.
hardware:
  sync_period_s: 0.02
  pdo_timeout_s: 30.0
