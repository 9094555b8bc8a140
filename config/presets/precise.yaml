# Preset "precise": MD symbols to 0.3 % (one standard error of T* and eta*) with N = 5000, the
# smallest N whose finite-size bias stays under a third of that (granshear.drive.min_particles),
# and two seeds per point so the scatter between independent runs checks the error bars. In the
# measured run (README, presets: ~2.5 CPU hours, 1 h 32 min on 2 cores) 84 of 88 symbols reached
# 0.3 %; four next to the folds of the S-shape, where T relaxes slowly, stopped at their caps
# (bars 0.32-0.69 %, flagged error_target_not_reached, drawn half-filled).
# Merged over config/config.yaml:  snakemake -j2 --configfile config/presets/precise.yaml
md:
  fig1: {engine: edmd, n_particles: auto, rel_error: 0.003, collisions_per_particle: 20000,
         seeds: [0, 1], runtime_min: 240}
  fig2: {engine: edmd, n_particles: auto, rel_error: 0.003, collisions_per_particle: 40000,
         seeds: [0, 1], runtime_min: 480}
  compare:
    rel_error: 0.003
    seeds: [0, 1]
    engines:
      edmd: {n_particles: auto, collisions_per_particle: 20000}
      dsmc: {n_particles: 20000, collisions_per_particle: 20000}
