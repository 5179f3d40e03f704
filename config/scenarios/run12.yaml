# Hua (1996) Run 12: initial conditions of MODEL.md §6.1 (Hua §3 and its run table).
# Common to all runs: rudder 0 deg, r0 = 0, psi0 = 0, stop at |heel| 50 deg or 60 s.
# Rudder angles: positive = starboard helm (model convention, MODEL.md §1.1).
name: run12
description: "Run 12: shallow water (+20 %), 180 t, ingress 5 t/s"
sources:
  - "Hua 1996, Int. Shipbuild. Progr. 43(435), §3 Run 12"
  - "MODEL.md §6.1 (initial conditions and run-specific changes)"
notes:
  - "H_h/d_e of Run 12 is not stated by Hua; 0.81 (the ship's value) is assumed."
t_end_s: 60.0
stop_heel_deg: 50.0
initial:
  speed_kn: 18.0
  drift_deg: 4.8             # tidal current from port (Hua §3): 4.8 deg = 1.5 kn at 18 kn
  water_t: 180.0
ingress:
  - rate_t_s: 5.0
    start_s: 0.0
    stop_speed_fraction: 0.9    # until V drops to 90 % of V0 (Hua §3)
model:
  ship:
    hh_over_de: 0.81            # not stated in the paper: assumed (MODEL.md §6.1 notes)
  options:
    shallow_water: true
timeline: []
