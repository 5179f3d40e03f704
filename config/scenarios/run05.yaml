# Hua (1996) Run 5: initial conditions of MODEL.md §6.1 (Hua §3 and its run table).
# Common to all runs: rudder 0 deg, r0 = 0, psi0 = 0, stop at |heel| 50 deg or 60 s.
# Rudder angles: positive = starboard helm (model convention, MODEL.md §1.1).
name: run05
description: "Run 5: capsize initiated by a sudden heel, then ingress at 15 t/s"
sources:
  - "Hua 1996, Int. Shipbuild. Progr. 43(435), §3 Run 5"
  - "MODEL.md §6.1 (initial conditions and run-specific changes)"
t_end_s: 60.0
stop_heel_deg: 50.0
initial:
  speed_kn: 18.0
  drift_deg: 0.0             # no current in this run
  water_t: 0.0
  roll_rate_deg_s: -2.0        # "sudden heel" [T], value not given; p0 = -2 deg/s [C] (MODEL.md §6.1)
ingress:
  - rate_t_s: 15.0
    start_s: 0.0
    stop_speed_fraction: 0.9    # until V drops to 90 % of V0 (Hua §3)
timeline: []
