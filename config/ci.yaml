# granshear CI configuration: the same rules as config/config.yaml on reduced grids and tiny
# simulations (seconds each). Use with: snakemake -j2 --configfile config/ci.yaml
# (--configfile is merged over config/config.yaml; every key the figures use is set here.)

phi: 0.01
simulate: true

theory:
  T_min: 1.0e-3
  T_max: 1.0e+2
  n_T: 150

fig1:
  sets:
    - {e1: 0.99, e2: 0.80}
    - {e1: 0.80, e2: 0.95}

fig2: {e1: 0.80, e2: 0.99}

fig3:
  e2: 0.99
  e1: [0.5, 0.7, 0.85, 0.95]
  fold_line_e1: {start: 0.50, stop: 0.90, num: 21}

fig4:
  e1: {start: 0.50, stop: 0.98, num: 5}
  e2: {start: 0.90, stop: 0.995, num: 8}
  boundary_e1: {start: 0.50, stop: 0.95, num: 4}

scurve:
  e1: 0.80
  e2: 0.99
  ramp:
    kind: log
    gamma_dot_min: 0.012
    gamma_dot_max: 0.0165
    rates: [1.0e-5, 1.0e-6]
    loops: [1.0e-5]
    n_out: 401
  md:                       # one small ramp per engine (seconds)
    engines:
      dsmc: {n_particles: 500, rates: [1.0e-5]}
      edmd: {n_particles: 108, rates: [1.0e-5]}
    seeds: [0]
    t_settle: 1000

md:
  fig1:
    engine: edmd
    n_particles: 108
    rel_error: 0.2            # exercises the error-target stop (min_particles(edmd, 0.2) = 75)
    collisions_per_particle: 20
    seeds: [0]
    runtime_min: 5
    mem_mb: 500
    sets:
      - {e1: 0.99, e2: 0.80, branches: [unique], gamma_dot: [0.01]}
      - {e1: 0.80, e2: 0.95, branches: [unique], gamma_dot: [0.02]}
  fig2:
    engine: edmd
    n_particles: 108
    rel_error: null           # fixed-length runs
    collisions_per_particle: 20
    seeds: [0]
    runtime_min: 5
    mem_mb: 500
    sets:
      - {e1: 0.80, e2: 0.99, branches: [lower, upper], gamma_dot: [0.0143]}
      - {e1: 0.80, e2: 0.99, branches: [unique], gamma_dot: [0.005]}
    stress: [0.001236]          # one stress-controlled run, on the middle branch
    stress_collisions_per_particle: 20
  compare:
    rel_error: null
    engines:
      edmd: {n_particles: 108, collisions_per_particle: 20}
      dsmc: {n_particles: 500, collisions_per_particle: 50}
    seeds: [0]
    runtime_min: 5
    mem_mb: 500
    sets:
      - {e1: 0.80, e2: 0.80, branches: [unique], gamma_dot: [0.02]}
      - {e1: 0.80, e2: 0.99, branches: [lower, upper], gamma_dot: [0.0142]}
  warmup:
    n_particles: 64
    collisions_per_particle: 2

density:
  phi: [0.05]
  boundary_e1: [0.7, 0.85]
  window: {e1: 0.80, e2: 0.99, phi: [0.02, 0.05]}
  flow_curve: {e1: 0.80, e2: 0.99, phi: [0.05], n_T: 60}
  md:
    n_particles: 250
    collisions_per_particle: 20
    seeds: [0]
    runtime_min: 5
    mem_mb: 500
    sets:
      - {e1: 0.80, e2: 0.99, phi: 0.05, branches: [lower, upper], gamma_dot: [0.0732]}
