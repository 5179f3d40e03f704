# Helm timing: when does the hard port helm still save her? (issue 11)
#   herald-sim sweep config/sweeps/helm_timing.yaml
# accident1987 (config/scenarios/accident1987.yaml): full ahead from the outer mole,
# 2.5 t/s over the sill from 40 s, about 8 t/s from 100 s at 18 kn until the speed
# falls to 90 %, hard port helm (35 deg) at 126 s. Its notes say that the port helm
# given 10-20 s earlier saves her in this model: this grid finds the boundary.
description: >-
  accident1987: the time of the hard port helm against the ingress rate at 18 kn
  (the phase from t = 100 s): capsized or saved, and how soon.
base: accident1987
axes:
  # Timeline entry 3 of accident1987: 'hard port helm', rudder -35 deg (port), s after
  # the mole. From 1 min before the water reaches 8 t/s to 1 min after the accident's 126 s.
  timeline.3.time_s:
    linspace: [40.0, 190.0, 76]
  # Ingress phase 1 of accident1987 (from t = 100 s), t/s: Hua's conclusion gives
  # 3-8 t/s; up to 10 t/s, his largest plausible rate (Discussion 1).
  ingress.1.rate_t_s:
    linspace: [3.0, 10.0, 29]
