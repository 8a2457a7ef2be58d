# The soft-link neck of the thesis (Table 4.1, Section 3.4): a 3D-printed
# NinjaFlex link bending with (nearly) constant curvature.
name: thesis-soft
kind: soft-link
description: Soft-link neck of the thesis prototype (Table 4.1), NinjaFlex link.
length_m: 0.107          # L0, Table 4.1
base_radius_m: 0.05      # a, Table 4.1
platform_radius_m: 0.05  # b, Table 4.1
winch_radius_m: 0.0075   # r, the group's code for the soft necks
cable_angles_deg: [90, 210, 330]
workspace:
  inclination_min_deg: 0
  inclination_max_deg: 40   # design requirement, Section 3.1
link:
  youngs_modulus_pa: 12.0e6   # NinjaFlex, Table 3.6
  density_kg_m3: 1040.0       # NinjaFlex, Table 3.6
  outer_diameter_m: 0.025     # equivalent section ("soft 25 mm" link); the twin scales its stiffness (configs/twin)
  inner_diameter_m: 0.0
# Safety limits (neckid/necks/limits.py), read by the IK, the virtual neck and the
# drives: |theta_i| at the winch shaft, the rated payload and the winch speed a
# target sequence may ask for.
limits:
  motor_position_max_rad: 8.0     # the drives' software position limit (CiA 402 0x607D)
  payload_max_kg: 3.0             # the thesis tests up to 1 kg (Sections 6.3 to 6.4.1)
  motor_velocity_max_rad_s: 20.0  # half the top speed of the twin drive (configs/twin)
