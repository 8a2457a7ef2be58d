# The simulated iPOS drives' bus for `neckid demo` (keys of neckid.hardware.config.HardwareConfig;
# the rest keep their defaults). SYNC every 20 ms, the TEO neck's period: the 50 Hz
# recording of the collection grid is one sample per SYNC, and the lock-step
# simulation of the bus costs half of what it does at the default 10 ms.
# pdo_timeout_s, sdo_timeout_s: the simulated drives answer from their own thread; on
# a loaded machine (the demo's evaluation runs two processes side by side, often next
# to other work) that thread can wait seconds for a core, and the defaults' 2 s TPDO
# wait and 0.3 s SDO wait passed for a silent drive. The lock-step clock is the SYNC
# count, so longer waits change no number; a drive that never answers still faults.
hardware:
  sync_period_s: 0.02
  pdo_timeout_s: 30.0
  sdo_timeout_s: 10.0
