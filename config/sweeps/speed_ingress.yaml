# The Run 2 family around Hua's conclusion (issue 11):
#   herald-sim sweep config/sweeps/speed_ingress.yaml
# Hua (1996), Conclusion: the capsize is consistent with 150-250 t of water before
# heeling, 3-8 t/s of ingress and 16-20 kn. Run 2 (18 kn, 200 t, 8 t/s, 4.8 deg drift)
# with the speed and the ingress rate swept a little beyond those ranges, for three
# initial amounts of water.
description: >-
  Run 2 family: initial speed x ingress rate x initial water on G deck, around Hua's
  conclusion (150-250 t before heeling, 3-8 t/s, 16-20 kn).
base: run02
axes:
  initial.speed_kn:
    linspace: [14.0, 22.0, 33]
  ingress.0.rate_t_s:
    linspace: [2.0, 10.0, 33]
  initial.water_t:
    values: [150.0, 200.0, 250.0]
