# The spring-based neck (Section 3.3): an ASTM A228 compression spring as the
# backbone (Table 3.1), coil diameter D = 0.03 m from the group's 2018 paper.
name: spring
kind: spring
description: Spring-based neck of the first prototype (Section 3.3, Table 3.1).
length_m: 0.1            # L0, Table 3.1
base_radius_m: 0.05      # a, Section 3.3.1.1
platform_radius_m: 0.05  # b
winch_radius_m: 0.010    # 20 mm rotating coupling (Section 3.3.3): r = 10 mm
cable_angles_deg: [90, 210, 330]
workspace:
  inclination_min_deg: 0
  inclination_max_deg: 40
spring:
  wire_diameter_m: 0.003     # d, Table 3.1
  coil_diameter_m: 0.03      # D
  active_coils: 15           # N_a, Table 3.1
  shear_modulus_pa: 80.0e9   # G, Table 3.1
  elastic_modulus_pa: 200.0e9  # E, Table 3.1
  # m_0 of Eq. 3.9. The thesis's one-cable analysis sets the external payload to
  # zero and does not give the platform mass; 0.1 kg is an estimate of a printed
  # 10 cm platform with its fittings.
  platform_mass_kg: 0.1
# Safety limits (neckid/necks/limits.py), read by the IK, the virtual neck and the
# drives: |theta_i| at the winch shaft, the rated payload and the winch speed a
# target sequence may ask for.
limits:
  motor_position_max_rad: 8.0     # the drives' software position limit (CiA 402 0x607D)
  payload_max_kg: 1.5             # Section 6.3 tests up to 1 kg on this neck
  motor_velocity_max_rad_s: 20.0  # half the top speed of the twin drive (configs/twin)
