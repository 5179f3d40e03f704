# Hua (1996) Run 1: initial conditions of MODEL.md §6.1 (Hua §3 and its run table).
# Common to all runs: rudder 0 deg, r0 = 0, psi0 = 0, stop at |heel| 50 deg or 60 s.
# Rudder angles: positive = starboard helm (model convention, MODEL.md §1.1).
name: run01
description: "Run 1: turning not considered; 600 t at 30 t/s in the first 20 s (Hua §3)"
sources:
  - "Hua 1996, Int. Shipbuild. Progr. 43(435), §3 Run 1"
  - "MODEL.md §6.1 (initial conditions and run-specific changes)"
t_end_s: 60.0
stop_heel_deg: 50.0
freeze_turning: true
initial:
  speed_kn: 18.0
  drift_deg: 0.0             # no current in this run
  water_t: 0.0
  heel_deg: -1.0               # seed [C]: K_w(0) = 0, an exactly upright ship stays upright (MODEL.md §6.1)
ingress:
  - rate_t_s: 30.0
    start_s: 0.0
    duration_s: 20.0            # "600 tonnes ... at a rate of 30 tonnes/sec during the first 20 seconds"
    stop_speed_fraction: null   # turning frozen: the speed never drops
timeline: []
