# How much does the verdict depend on the reconstruction's uncertain readings? (issue 11)
#   herald-sim sweep config/sweeps/reading_uncertainty.yaml
# Monte Carlo over the readings of MODEL.md §8 and the uncertain particulars, for Run 2
# and for the accident replay. The answer depends on these distributions: each is
# stated with its reason. Every other key keeps the reference reading.
description: >-
  Monte Carlo over the uncertain readings and particulars (G_g, H_h/d_e, x_a, mass,
  heel coupling, water formula) for Run 2 and accident1987: the probability that she
  capsizes and the spread of the time to capsize.
base: run02
samples: 2000
seed: 1987
axes:
  scenario:
    values: [run02, accident1987]
  options.g_g_m:
    triangular: [-1.4, -1.11, 0.0]
    reason: >-
      Mode -1.11 m: minus the load-line freeboard of G deck, the added-buoyancy couple
      that reproduces Hua's statics (MODEL.md §3.6). Down to -1.4 m for a deck edge
      raised by sheer and camber; up to 0, the no-couple reading (static capacity 854 t
      against Hua's 750 t). +2.92 m (water weighed alone, 1075 t) is excluded: it
      contradicts Hua's statics.
  ship.hh_over_de:
    triangular: [0.7, 0.81, 1.3]
    reason: >-
      Mode 0.81, Hua's interpolation on B/d between Hirano's ships A and B (MODEL.md
      §3.5); the interpolation is uncertain by about the spread between the two ships,
      skewed upwards because Hua's own runs 8-11 explore 1.0-1.8.
  ship.x_a_m:
    uniform: [4.5, 5.0]
    reason: >-
      Table 2 prints 5.00 m, the text gives about 4.5 m from strip theory (MODEL.md
      §5.1): no reason to prefer either end.
  ship.mass_t:
    uniform: [8600.0, 8780.0]
    reason: >-
      Hua's 'about 8600 tonnes' against rho C_b L B d = 8780 t (MODEL.md §5.1): the
      displacement lies between the two.
  hull.kappa_beta_per_deg:
    normal: [0.03, 0.005]
    truncate: [0.015, 0.045]
    reason: >-
      The slope of N'_beta's heel ratio read off Hirano's Fig. 2(b) over 0-15 deg: a
      reading uncertainty of about 15 % (one sd), truncated at 3 sd.
  hull.kappa_r_per_deg:
    normal: [-0.0425, 0.005]
    truncate: [-0.0575, -0.0275]
    reason: >-
      The slope of N'_r's heel ratio read off Hirano's Fig. 2(d): as kappa_beta, about
      12 % (one sd), truncated at 3 sd.
  options.heel_coupling:
    choice: [clip, cap]
    weights: [3, 1]
    reason: >-
      The clip of the N'_r ratio at 0 is the calibration choice (MODEL.md §3.3); capping
      both slopes at Hirano's 15 deg data span is the alternative kept, less likely
      (it over-damps the turn at the printed end states). The unclipped reading reverses
      the yaw damping beyond 23.5 deg and is excluded.
  options.water_formula:
    choice: [eq16, eq15, box]
    weights: [2, 1, 1]
    reason: >-
      eq16 is the formula Hua used; eq15 is the tetrahedron the derivation starts from,
      and box the exact flat-deck body whose statics are still disputed (MODEL.md §3.6):
      half the weight on Hua's, the rest shared.
