# The soft neck mounted in the humanoid TEO (thesis Section 3.5):
# anchor radius and link length from the group's code for the TEO neck.
name: teo
kind: soft-link
description: Soft neck of the humanoid robot TEO (Section 3.5), Maxon RE16 + GP16A 24:1.
length_m: 0.1085
base_radius_m: 0.052
platform_radius_m: 0.052
winch_radius_m: 0.0075
cable_angles_deg: [90, 210, 330]
workspace:
  inclination_min_deg: 0
  inclination_max_deg: 40
link:
  youngs_modulus_pa: 12.0e6
  density_kg_m3: 1040.0
  outer_diameter_m: 0.025
  inner_diameter_m: 0.0
# Safety limits (neckid/necks/limits.py), read by the IK, the virtual neck and the
# drives: |theta_i| at the winch shaft, the rated payload and the winch speed a
# target sequence may ask for.
limits:
  motor_position_max_rad: 8.0     # the drives' software position limit (CiA 402 0x607D)
  payload_max_kg: 3.0             # the thesis tests up to 1 kg (Sections 6.3 to 6.4.1)
  motor_velocity_max_rad_s: 20.0  # half the top speed of the twin drive (configs/twin)
