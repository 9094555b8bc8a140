# Preset "precise": MD symbols to ~0.3 % (T*, eta*), with two seeds per point so the scatter
# between independent runs checks the block-average error bars (which near a fold can miss a slow
# mode of T, see README). Cost extrapolated from the measured EDMD speed: about 1.5 h on 2 cores.
# Merged over config/config.yaml:  snakemake -j2 --configfile config/presets/precise.yaml
md:
  fig1: {engine: edmd, n_particles: 4000, collisions_per_particle: 6000, seeds: [0, 1]}
  fig2: {engine: edmd, n_particles: 4000, collisions_per_particle: 6000, seeds: [0, 1]}
  compare:
    seeds: [0, 1]
    engines:
      edmd: {n_particles: 4000, collisions_per_particle: 6000}
      dsmc: {n_particles: 20000, collisions_per_particle: 5000}
