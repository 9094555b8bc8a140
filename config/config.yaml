# granshear: the parameter sets of the paper's four figures (default target of `snakemake -j2`).
#
# Reduced units m = d = v_c = 1 everywhere (src/granshear/__init__.py):
#   T* = T/(m v_c^2), gamma_dot* = gamma_dot d/v_c, eta* = eta d^2/(m v_c).
# Allowed values and defaults: config/schema.yaml (a bad value stops the run at once and names the
# key). To extend a figure, edit its lists below and rerun: only the new or changed jobs run.
#
# A grid is a list of numbers or {start, stop, num, spacing: linear|log} (both ends included).

phi: 0.01                 # volume fraction (the paper's dilute gas)
simulate: true            # false: theory curves only, no simulation job is scheduled

theory:                   # flow curves gamma_dot*(T*), eta*(T*), ... on a log grid of T*
  T_min: 1.0e-3
  T_max: 1.0e+2
  n_T: 400

fig1:                     # rows T*, dT*, eta* vs gamma_dot*; one column per set
  sets:
    - {e1: 0.99, e2: 0.80}   # (a) e1 > e2: smooth crossover between two Bagnold laws
    - {e1: 0.80, e2: 0.95}   # (b) e1 < e2, below the S-shape boundary

fig2: {e1: 0.80, e2: 0.99}  # the S-shaped eta*(gamma_dot*)

fig3:                     # eta*(gamma_dot*, e1) at fixed e2, and the fold line
  e2: 0.99
  e1: {start: 0.50, stop: 0.98, num: 17}          # 17 curves, step 0.03
  fold_line_e1: {start: 0.50, stop: 0.90, num: 201}  # finer, for the line of folds (ends at the cusp, e1 ~ 0.893)

fig4:                     # phase diagram in (e1, e2)
  # The S-region is a strip e2 > e2_c(e1) with e2_c between ~0.92 (e1 -> 0) and 1 (e1 -> 1),
  # so the e2 axis is zoomed to [0.9, 1).
  e1: {start: 0.50, stop: 0.99, num: 50}          # classification grid
  e2: {start: 0.90, stop: 0.9975, num: 40}
  boundary_e1: {start: 0.50, stop: 0.99, num: 99} # root-found boundary e2_c(e1)

scurve:                   # supplementary figure (theory): branch stability and shear-rate ramps
  e1: 0.80                # the S-shaped law of Fig. 2 (Grad's bistable window:
  e2: 0.99                # 0.01370 < gamma_dot* < 0.01477)
  ramp:                   # up from gamma_dot_min to gamma_dot_max and back, from the lower branch
    kind: log             # rate = d ln gamma_dot*/dt* (units v_c/d); 'linear': d gamma_dot*/dt*
    gamma_dot_min: 0.012
    gamma_dot_max: 0.0165
    # slower than ~1e-5 the jumps lie within a few % of the folds (delay ~ rate^(2/3)); faster
    # than ~3e-5, T cannot follow and a sweep ends before its jump
    rates: [1.0e-4, 3.0e-5, 1.0e-5, 3.0e-6, 1.0e-6, 3.0e-7, 1.0e-7, 3.0e-8, 1.0e-8]
    loops: [1.0e-5, 1.0e-6, 1.0e-7]   # drawn in the figure
  md:                     # simulated ramps over the same range (panels e, f: T* and eta* loops
                          # with the theory's under the same ramp; their jumps in panel d);
                          # seconds (DSMC) to a minute (EDMD) each. The jump rates against the
                          # ramp rate with error bars: benchmarks/bench_ramp.py
    engines:
      dsmc: {n_particles: 4000, rates: [1.0e-5, 1.0e-6]}
      edmd: {n_particles: 1000, rates: [1.0e-5]}
    seeds: [0, 1, 2]
    t_settle: 1000        # time t* on the lower branch at gamma_dot_min before the ramp starts

# Simulations overlaid on Figs. 1 and 2. One job per (engine, e1, e2, gamma_dot*, branch, seed).
# branches: 'unique' starts from Grad's single steady state; 'lower'/'upper' start from the lowest /
# highest theoretical root (outside the window: from the e1 / e2 Bagnold temperature) to look for
# hysteresis. Sizes: every run goes on until T* and eta* are known to rel_error (1 %) or its cap;
# the whole default run takes ~11 min on 2 cores (README); other accuracies: config/presets/.
md:
  fig1:
    engine: edmd
    n_particles: 2000
    rel_error: 0.01           # every run goes on until T* and eta* are known to 1 % (one s.e.)
    collisions_per_particle: 3000   # ... or stops at this cap (flagged error_target_not_reached)
    seeds: [0]
    runtime_min: 30
    mem_mb: 1000
    sets:
      - e1: 0.99
        e2: 0.80
        branches: [unique]
        gamma_dot: [0.001, 0.003, 0.01, 0.03, 0.1]
      - e1: 0.80
        e2: 0.95
        branches: [unique]
        gamma_dot: [0.003, 0.01, 0.02, 0.05, 0.1]
  fig2:
    engine: edmd
    n_particles: 2000
    rel_error: 0.01
    # next to the folds T relaxes slowly (s = dlnγ̇/dlnT -> 0) and 1 % takes ~10^4 collisions per
    # particle at N = 2000 (benchmarks/bench_rel_error.py), far from them ~10^2: the cap
    collisions_per_particle: 24000
    seeds: [0]
    runtime_min: 60
    mem_mb: 1000
    sets:
      # Grad's bistable window for (0.80, 0.99) is 0.0137 < gamma_dot* < 0.0148 (~8% wide);
      # MD's is shifted by a few % (density: collision rates x chi(phi) = 1.026; Grad's error), so
      # both starts span -12% .. +12% around it, densest where the MD branches end.
      - e1: 0.80
        e2: 0.99
        branches: [lower, upper]
        gamma_dot: [0.012, 0.013, 0.0134, 0.0138, 0.0143, 0.0147, 0.0151, 0.0155, 0.0165]
      - e1: 0.80
        e2: 0.99
        branches: [unique]
        gamma_dot: [0.004, 0.008, 0.03, 0.06]
    # stress-controlled runs (diamonds): the shear rate follows a feedback holding -P_xy* at each
    # sigma*, started on Grad's state there; one on the lower branch (Grad T* = 0.10), two on the
    # middle one (T* = 0.25, 0.35), one on the upper (T* = 0.70). T relaxes ~10x faster under
    # stress control than under rate control near the folds, hence the shorter runs
    stress: [0.000742, 0.001236, 0.001432, 0.002024]
    stress_collisions_per_particle: 2500
  compare:                # supplementary figure: every point run by every engine listed here
    rel_error: 0.01
    engines:
      edmd: {n_particles: 2000, collisions_per_particle: 4000}
      dsmc: {n_particles: 10000, collisions_per_particle: 2000}
    seeds: [0]
    runtime_min: 60
    mem_mb: 1000
    sets:
      - {e1: 0.80, e2: 0.80, branches: [unique], gamma_dot: [0.02]}
      - {e1: 0.90, e2: 0.90, branches: [unique], gamma_dot: [0.02]}
      - {e1: 0.99, e2: 0.80, branches: [unique], gamma_dot: [0.01]}
      - {e1: 0.80, e2: 0.95, branches: [unique], gamma_dot: [0.02]}
      - {e1: 0.80, e2: 0.99, branches: [lower, upper], gamma_dot: [0.0142]}
  # each run's state goes to <result>.ckpt every so many seconds of wall time (null: never); a
  # job killed mid-run (kill -9, a cluster's time limit) and started again continues from it
  checkpoint_every_s: 300
  warmup:                 # compiles each engine's numba kernels once, before the real runs
    n_particles: 64
    collisions_per_particle: 2

# Finite density (supplementary Fig. 5 and fig_density): the Enskog–Grad theory (granshear.enskog)
# and EDMD at the set's own phi, started from the Enskog steady state (branches as above, roots of
# the Enskog flow curve). The top-level phi above is the letter's dilute gas and is not used here.
density:
  phi: [0.1, 0.3]                     # Fig. 5(a): one boundary e2_c(e1) per phi (with the dilute one)
  boundary_e1: [0.5, 0.8, 0.9]        # ~10-40 s per e1 and phi; the boundary moves by < 1.3e-3
                                      # in e2 up to phi = 0.3 (benchmarks/density_md.py, notes)
  window:                             # Fig. 5(b): the bistable window of this law against phi
    e1: 0.80
    e2: 0.99
    phi: {start: 0.01, stop: 0.3, num: 8}
  flow_curve:                         # fig_density: eta*(gamma_dot*) with EDMD symbols
    e1: 0.80
    e2: 0.99
    phi: [0.05, 0.2]
    n_T: 200
  md:                                 # N = 1000: box side 22 d at phi = 0.05, 13.8 d at 0.2
    n_particles: 1000
    collisions_per_particle: 1000     # ~2-4 min per run on a shared core; T* error ~1-3 %
    seeds: [0]
    runtime_min: 60
    mem_mb: 1000
    sets:
      # Enskog windows: 0.0705 < gamma_dot* < 0.0760 (phi 0.05), 0.2521 < gamma_dot* < 0.2709 (0.2):
      # inside from both branches, and one point above each window
      - {e1: 0.80, e2: 0.99, phi: 0.05, branches: [lower, upper], gamma_dot: [0.0732]}
      - {e1: 0.80, e2: 0.99, phi: 0.05, branches: [unique], gamma_dot: [0.083]}
      - {e1: 0.80, e2: 0.99, phi: 0.2, branches: [lower, upper], gamma_dot: [0.2615]}
      - {e1: 0.80, e2: 0.99, phi: 0.2, branches: [unique], gamma_dot: [0.30]}
