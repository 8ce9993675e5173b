"""Calibration of HV driver types from trajectory data (SPEC §4; paper §III-A, B, D).

Pipeline (:func:`ncl_sumo.calibration.pipeline.calibrate`, CLI ``python -m ncl_sumo calibrate``)::

    loader      CSV (INTERACTION layout, or an adapter from layouts) → checked Track objects
    paths       expected paths: movement median paths [D7], or lanes of a map (osm_map)
    events      vehicle pairs on crossing / merging paths with PET < 3 s
    clustering  8 speed/acceleration statistics → K-means, elbow rule, names (Table 1)
    demonstrations  6 action rollouts + the recorded horizon per decision point → features
    irl         max-entropy IRL on the feature tensor, Eqs. 5–10 with [D8] (Table 3)
    pipeline    all of it, outputs written atomically, driver_types.json for --drivers

Model notes (decisions this package makes where the paper and SPEC are silent):

- Positions: INTERACTION's box centres become front-bumper centres (``+ length/2`` along ψ).
  Acceleration = d|v|/dt smoothed over 0.5 s. Clustering features use each vehicle's whole
  recorded track; a vehicle in several events is clustered once.
- Movements: arms are found by clustering the angles of track end points around the junction
  centre (gaps > 20°); tracks that start or end inside the junction get the median path
  they fit best, or none (then no IRL decisions).
- Events: the conflict zone of a pair is the overlap of the two swept paths cut to 4.5 m
  around where they meet (so a merge zone does not run down the whole exit lane); same entry
  arm = following/diverging = no event; a negative PET (simultaneous occupancy) is kept.
- Elbow: the k farthest below the chord of the normalised SSE curve ("kneedle").
- IRL: decision points every H (1 s) while the recording covers the horizon; rollouts clamp
  speed to max(cluster v*, current speed); the one rollout that reproduces the expert's own
  trajectory is dropped as a duplicate; L-BFGS-B with θ ≥ 0, λ = 0.01 on the summed
  log-likelihood; Algorithm 1's projected gradient ascent with a step 1/(curvature bound).
- Maps: a minimal Lanelet2 OSM reader (no ``lanelet2`` package needed): lanelet centre
  lines, successor chains, UTM projection like the INTERACTION tools.
"""
