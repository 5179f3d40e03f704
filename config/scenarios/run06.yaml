# Hua (1996) Run 6: initial conditions of MODEL.md §6.1 (Hua §3 and its run table).
# Common to all runs: rudder 0 deg, r0 = 0, psi0 = 0, stop at |heel| 50 deg or 60 s.
# Rudder angles: positive = starboard helm (model convention, MODEL.md §1.1).
name: run06
description: "Run 6: shallow water, Y'_beta and N'_beta +20 % (h about 2d)"
sources:
  - "Hua 1996, Int. Shipbuild. Progr. 43(435), §3 Run 6"
  - "MODEL.md §6.1 (initial conditions and run-specific changes)"
t_end_s: 60.0
stop_heel_deg: 50.0
initial:
  speed_kn: 18.0
  drift_deg: 4.8             # tidal current from port (Hua §3): 4.8 deg = 1.5 kn at 18 kn
  water_t: 200.0
ingress:
  - rate_t_s: 8.0
    start_s: 0.0
    stop_speed_fraction: 0.9    # until V drops to 90 % of V0 (Hua §3)
model:
  options:
    shallow_water: true
timeline: []
