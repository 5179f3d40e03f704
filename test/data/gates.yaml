# A short scenario for the end-to-end bag test: Run 2's start (18 kn, 4.8 deg drift,
# 200 t at 8 t/s) with two timeline entries after t = 0, so that the live replay passes
# two of the player's gates (a throttle and a helm command) before it capsizes.
name: gates
description: "Run 2 with more throttle at 5 s and 10 deg starboard helm at 15 s (test scenario)"
t_end_s: 60.0
stop_heel_deg: 50.0
initial:
  speed_kn: 18.0
  drift_deg: 4.8
  water_t: 200.0
ingress:
  - rate_t_s: 8.0
    start_s: 0.0
    stop_speed_fraction: 0.9
timeline:
  - {time_s: 0.0, label: "start of the test"}
  - {time_s: 5.0, throttle: 0.9, label: "throttle 0.9"}
  - {time_s: 15.0, rudder_deg: 10.0}
