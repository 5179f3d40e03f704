# The capsize of the Herald of Free Enterprise, Zeebrugge, 6 March 1987, as published.
# Sim time 0 = 18:24:00 GMT by the inquiry's clock (19:24 CET, Belgian local time),
# the ship passing the outer mole: time_origin stamps /clock and the bag from there.
# Rudder angles: positive = starboard helm (model convention, MODEL.md §1.1).
# [T] stated in a source, [A] assumed here where the sources are silent.
name: accident1987
description: >-
  Accident replay: departure from the berth 18:05, outer mole 18:24, acceleration to
  18 kn in about 120 s with the bow doors open, water on G deck, hard port helm as the
  heel and the starboard swing begin, capsize to port while turning to starboard.
sources:
  - "Departure from the berth 18:05, outer mole passed 18:24 (GMT): Sheen inquiry (Report of Court No. 8074, 1987), as quoted in the project brief [T]"
  - "About 120 s to accelerate to 18 kn after the outer breakwater, about 570 m run: Hua 1996, Discussion 1 [T]"
  - "Water before heeling 150-250 t, ingress 3-8 t/s, 16-20 kn: Hua 1996, Conclusion [T]"
  - "Maximal ingress rate not more than about 10 t/s; 60-100 t on G deck when water was seen on the stairway: Hua 1996, Discussion 1 [T]"
  - "Tidal current from port, 4.8 deg drift = 1.5 kn at 18 kn: Hua 1996 §3 [T]"
  - "Hard port helm, but she turned to starboard when the heel started: Hua 1996, Discussion 6 [T]"
  - "Capsize within about 30-50 s once heeling started; wreck about 800 m from the channel: Hua 1996, Conclusion and Discussion 10 [T]"
notes:
  - "[A] Speed at the outer mole 2 kn and full throttle (1.0 = thrust of the 22 kn service speed) until 18 kn: with eq. (6) this reaches 18 kn at about 100 s after about 590 m, matching Hua's 120 s / 570 m."
  - "[A] The tidal current enters as the drift angle 4.8 deg at t = 0 (as in Hua's runs) and as a track-only current of 1.5 kn from port (MODEL.md §4.3)."
  - "[A] Ingress 2.5 t/s from t = 40 s (bow wave over the open bow door sill from about 10.5 kn), 8 t/s from t = 100 s at 18 kn until the speed falls to 90 %: 150 t on G deck at 18 kn, inside Hua's 150-250 t and 3-8 t/s."
  - "[A] Hard port helm at t = 126 s, when this model shows the heel near 20 deg and the bow swinging to starboard; given 10-20 s earlier, the port helm saves her in this model (as Hua's 35 deg port-helm run found for less water), so the timing is the least certain item."
  - "The model stops at 50 deg heel: the drift of the wreck to about 800 m off the route, heading nearly 180 deg off course, happened after capsize (Hua Discussion 10) and is not simulated."
time_origin: '1987-03-06T18:24:00Z'
t_end_s: 300.0
stop_heel_deg: 50.0
track_current: true
throttle: 1.0
initial:
  speed_kn: 2.0
  drift_deg: 4.8
  water_t: 0.0
ingress:
  - rate_t_s: 2.5
    start_s: 40.0
    stop_speed_fraction: null
  - rate_t_s: 8.0
    start_s: 100.0
    stop_speed_fraction: 0.9
timeline:
  - {time_s: 0.0, label: "18:24:00 outer mole passed, full ahead, bow doors open"}
  - {time_s: 40.0, label: "18:24:40 bow wave over the G-deck sill: water flows in"}
  - {time_s: 100.0, throttle: 0.669, label: "18:25:40 18 kn reached, ingress about 8 t/s"}
  - {time_s: 126.0, rudder_deg: -35.0, label: "18:26:06 hard port helm"}
