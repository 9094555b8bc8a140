# Preset "precise": MD symbols to 0.3 % (one standard error of T* and eta*) with N = 5000, the
# smallest N whose finite-size bias stays under a third of that (granshear.drive.min_particles),
# and two seeds per point so the scatter between independent runs checks the error bars. Next to
# the folds of the S-shape (T relaxes slowly) 0.3 % would take ~10^5 collisions per particle:
# those runs stop at the cap and are flagged error_target_not_reached (their bars say what they
# reached, ~0.5-1 %). Not timed end to end: several hours on 2 cores.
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
