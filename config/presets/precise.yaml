# Preset "precise": MD symbols to ~0.3 % (T*, eta*) away from the folds of the S-shape and ~1-1.5 %
# next to them (where T relaxes slowly; each of the two seeds there is as long as the default
# config's single run), with two seeds per point so the scatter between independent runs checks
# the error bars. Cost extrapolated from the measured EDMD speed: about 50 min on 2 cores.
# Merged over config/config.yaml:  snakemake -j2 --configfile config/presets/precise.yaml
md:
  fig1: {engine: edmd, n_particles: 4000, collisions_per_particle: 6000, seeds: [0, 1]}
  fig2: {engine: edmd, n_particles: 4000, collisions_per_particle: 6000, seeds: [0, 1]}
  compare:
    seeds: [0, 1]
    engines:
      edmd: {n_particles: 4000, collisions_per_particle: 6000}
      dsmc: {n_particles: 20000, collisions_per_particle: 5000}
