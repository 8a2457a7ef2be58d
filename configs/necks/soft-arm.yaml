# The soft arm (Section 3.6): tendons routed through the link's asymmetric
# prismatic sections, rest tendon length 0.2 m, winch radius 9.3 mm (Eq. 3.25).
name: soft-arm
kind: soft-arm
description: Soft arm with tendons routed through the link (Section 3.6).
length_m: 0.2            # L_o, rest tendon length (Eq. 3.25)
base_radius_m: 0.03      # tendon circle at the base (equal to the routing radius)
platform_radius_m: 0.03
# d: distance of the tendon holes from the link's axis. The thesis gives the
# ratio d1 < d2 (Figure 3.29) but no number; 30 mm is an estimate from its
# figures. Change it to your arm's routing.
routing_radius_m: 0.03
winch_radius_m: 0.0093   # R, Eq. 3.25
cable_angles_deg: [90, 210, 330]
workspace:
  inclination_min_deg: 0
  inclination_max_deg: 40
link:
  youngs_modulus_pa: 12.0e6
  density_kg_m3: 1040.0
  outer_diameter_m: 0.03
  inner_diameter_m: 0.0
# Safety limits (neckid/necks/limits.py), read by the IK, the virtual neck and the
# drives: |theta_i| at the winch shaft, the rated payload and the winch speed a
# target sequence may ask for.
limits:
  motor_position_max_rad: 8.0     # the drives' software position limit (CiA 402 0x607D)
  payload_max_kg: 3.0             # the thesis tests up to 1 kg (Sections 6.3 to 6.4.1)
  motor_velocity_max_rad_s: 20.0  # half the top speed of the twin drive (configs/twin)
