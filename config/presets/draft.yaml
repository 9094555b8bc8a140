# Preset "draft": every simulation symbol to 5 % (one standard error of T* and eta*), in a few
# minutes on 2 cores. Figs. 1-2 take their symbols from DSMC (the Boltzmann limit: no
# finite-density effects, see README) instead of MD; the comparison figure runs both engines.
# N: at least granshear.drive.min_particles(engine, 0.05) (EDMD 300, DSMC 78); the DSMC's 1000
# keeps the points next to the folds on their branch.
# Merged over config/config.yaml:  snakemake -j2 --configfile config/presets/draft.yaml
md:
  fig1: {engine: dsmc, n_particles: 1000, rel_error: 0.05, collisions_per_particle: 3000}
  fig2: {engine: dsmc, n_particles: 1000, rel_error: 0.05, collisions_per_particle: 12000}
  compare:
    rel_error: 0.05
    engines:
      edmd: {n_particles: auto, collisions_per_particle: 4000}
      dsmc: {n_particles: 1000, collisions_per_particle: 2000}
