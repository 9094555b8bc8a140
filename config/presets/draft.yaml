# Preset "draft": every figure in about 3 minutes on 2 cores, simulation symbols to ~5 %.
# Figs. 1-2 take their symbols from DSMC (the Boltzmann limit: no finite-density effects, see
# README) instead of MD; the comparison figure uses short runs of both engines; theory unchanged.
# Sizes from benchmarks/bench_dsmc.py and bench_trade_md.py (cheapest settings for 5 %).
# Merged over config/config.yaml:  snakemake -j2 --configfile config/presets/draft.yaml
md:
  fig1: {engine: dsmc, n_particles: 1000, collisions_per_particle: 300}
  fig2: {engine: dsmc, n_particles: 1000, collisions_per_particle: 1000}
  compare:
    engines:
      edmd: {n_particles: 1000, collisions_per_particle: 250}
      dsmc: {n_particles: 1000, collisions_per_particle: 300}
