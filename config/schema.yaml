$schema: "https://json-schema.org/draft/2020-12/schema"
title: granshear workflow configuration
description: >
  Parameters of the four figures of the paper and of the simulations overlaid on Figs. 1-2.
  All quantities reduced with m = d = v_c = 1 (see src/granshear/__init__.py).
  Every "description" below is printed as the allowed range when a value is rejected.
type: object
additionalProperties: false
required: [phi, fig1, fig2, fig3, fig4]

$defs:
  restitution:
    type: number
    exclusiveMinimum: 0
    maximum: 1
    description: "a restitution coefficient: a number with 0 < e <= 1"
  restitution_inelastic:
    type: number
    exclusiveMinimum: 0
    exclusiveMaximum: 1
    description: "a restitution coefficient of a dissipative law: a number with 0 < e < 1"
  positive:
    type: number
    exclusiveMinimum: 0
    description: "a number > 0"
  grid:
    description: >-
      a grid: a non-empty list of numbers, or a mapping {start, stop, num (>= 1), spacing: linear|log}
      with both ends included
    anyOf:
      - type: array
        minItems: 1
        items: {type: number}
      - type: object
        additionalProperties: false
        required: [start, stop, num]
        properties:
          start: {type: number}
          stop: {type: number}
          num: {type: integer, minimum: 1, description: "an integer >= 1"}
          spacing: {enum: [linear, log], default: linear, description: "'linear' or 'log'"}
  e_grid:
    description: >-
      a grid of restitution coefficients (each 0 < e <= 1): a list of numbers, or
      {start, stop, num (>= 1), spacing: linear|log}
    anyOf:
      - type: array
        minItems: 1
        items: {$ref: "#/$defs/restitution"}
      - type: object
        additionalProperties: false
        required: [start, stop, num]
        properties:
          start: {$ref: "#/$defs/restitution"}
          stop: {$ref: "#/$defs/restitution"}
          num: {type: integer, minimum: 1, description: "an integer >= 1"}
          spacing: {enum: [linear, log], default: linear, description: "'linear' or 'log'"}
  e_set:
    type: object
    additionalProperties: false
    required: [e1, e2]
    description: "a restitution law {e1, e2}: e = e1 below v_c, e2 above, each 0 < e <= 1, not both 1"
    properties:
      e1: {$ref: "#/$defs/restitution"}
      e2: {$ref: "#/$defs/restitution"}
    not:
      properties: {e1: {const: 1}, e2: {const: 1}}
  md_set:
    type: object
    additionalProperties: false
    required: [e1, e2, gamma_dot]
    description: "a simulated set {e1, e2, gamma_dot: [...], branches: [lower|upper|unique ...]}"
    properties:
      e1: {$ref: "#/$defs/restitution"}
      e2: {$ref: "#/$defs/restitution"}
      gamma_dot:
        type: array
        description: "a list of shear rates gamma_dot* = gamma_dot d / v_c, each > 0 (may be empty)"
        items: {$ref: "#/$defs/positive"}
      branches:
        type: array
        minItems: 1
        uniqueItems: true
        default: [unique]
        description: >-
          a non-empty list of start states among 'lower', 'upper' (lowest / highest root of Grad's
          theory: two runs per point, for hysteresis) and 'unique' (one run from the single root)
        items: {enum: [lower, upper, unique], description: "one of 'lower', 'upper', 'unique'"}
  md_figure:
    type: object
    additionalProperties: false
    required: [sets]
    properties:
      engine:
        enum: [edmd, dsmc]
        default: edmd
        description: "'edmd' (event-driven MD) or 'dsmc' (direct simulation Monte Carlo)"
      n_particles:
        type: [integer, string]
        minimum: 2
        pattern: "^auto$"
        default: 1000
        description: >-
          an integer >= 2, or 'auto' with rel_error set (the smallest N whose finite-size bias
          stays under a third of rel_error, granshear.drive.min_particles)
      collisions_per_particle:
        type: number
        exclusiveMinimum: 0
        default: 200
        description: "a number > 0 (total collisions per particle of one run, transient included; the cap with rel_error)"
      rel_error:
        type: [number, "null"]
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: null
        description: >-
          a number with 0 < rel_error < 1, or null (fixed-length runs): each run continues until
          the relative one-standard-error bars of T* and eta* are both at most rel_error, with
          collisions_per_particle as its cap (a run reaching the cap is flagged
          error_target_not_reached)
      seeds:
        type: array
        minItems: 1
        uniqueItems: true
        default: [0]
        description: "a non-empty list of distinct integers >= 0"
        items: {type: integer, minimum: 0, description: "an integer >= 0"}
      runtime_min:
        type: number
        exclusiveMinimum: 0
        default: 60
        description: "a number > 0: wall-time request of one run in minutes (cluster schedulers)"
      mem_mb:
        type: integer
        minimum: 100
        default: 1000
        description: "an integer >= 100: memory request of one run in MB"
      stress:
        description: >-
          Fig. 2 only: the imposed shear stresses sigma* = -P_xy* d^3/(m v_c^2) of stress-controlled
          runs (granshear.<engine>.run_stress, one per value and seed, started on Grad's state at
          that stress): a list of numbers > 0 (empty: none), or a grid {start, stop, num,
          spacing: linear|log} of numbers > 0
        anyOf:
          - type: array
            items: {$ref: "#/$defs/positive"}
          - type: object
            additionalProperties: false
            required: [start, stop, num]
            properties:
              start: {$ref: "#/$defs/positive"}
              stop: {$ref: "#/$defs/positive"}
              num: {type: integer, minimum: 1, description: "an integer >= 1"}
              spacing: {enum: [linear, log], default: linear, description: "'linear' or 'log'"}
      stress_collisions_per_particle:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
        description: >-
          a number > 0, or null (then collisions_per_particle): the collisions per particle of
          each stress-controlled run (T relaxes ~10x faster under stress control near the folds)
      sets:
        type: array
        description: "a list of simulated sets (may be empty: no simulation symbols)"
        items: {$ref: "#/$defs/md_set"}

  engine_size:
    type: object
    additionalProperties: false
    required: [n_particles, collisions_per_particle]
    description: "{n_particles: integer >= 2, collisions_per_particle: number > 0}"
    properties:
      n_particles:
        type: [integer, string]
        minimum: 2
        pattern: "^auto$"
        description: "an integer >= 2, or 'auto' with rel_error set (granshear.drive.min_particles)"
      collisions_per_particle:
        type: number
        exclusiveMinimum: 0
        description: "a number > 0 (total collisions per particle of one run, transient included)"
  ramp_engine:
    type: object
    additionalProperties: false
    required: [n_particles, rates]
    description: "{n_particles: integer >= 2, rates: non-empty list of distinct numbers > 0}"
    properties:
      n_particles:
        type: integer
        minimum: 2
        maximum: 10000000
        description: "an integer in [2, 10^7]"
      rates:
        type: array
        minItems: 1
        uniqueItems: true
        description: >-
          a non-empty list of distinct ramp rates, each > 0 (the units of scurve.ramp.rates); a
          ramp may take at most 10^6 collisions per particle (config check)
        items: {$ref: "#/$defs/positive"}
  md_compare:
    type: object
    additionalProperties: false
    required: [engines, sets]
    description: "the engine comparison: every point is run by every engine listed under 'engines'"
    properties:
      engines:
        type: object
        additionalProperties: false
        minProperties: 1
        description: "sizes per engine, keys among 'edmd', 'dsmc'"
        properties:
          edmd: {$ref: "#/$defs/engine_size"}
          dsmc: {$ref: "#/$defs/engine_size"}
      rel_error:
        type: [number, "null"]
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: null
        description: >-
          a number with 0 < rel_error < 1, or null (fixed-length runs): each run continues until
          the relative one-standard-error bars of T* and eta* are both at most rel_error, with
          collisions_per_particle as its cap (a run reaching the cap is flagged
          error_target_not_reached)
      seeds:
        type: array
        minItems: 1
        uniqueItems: true
        default: [0]
        description: "a non-empty list of distinct integers >= 0"
        items: {type: integer, minimum: 0, description: "an integer >= 0"}
      runtime_min:
        type: number
        exclusiveMinimum: 0
        default: 60
        description: "a number > 0: wall-time request of one run in minutes (cluster schedulers)"
      mem_mb:
        type: integer
        minimum: 100
        default: 1000
        description: "an integer >= 100: memory request of one run in MB"
      sets:
        type: array
        description: "a list of compared sets (may be empty: no comparison figure)"
        items: {$ref: "#/$defs/md_set"}

  volume_fraction_theory:
    type: number
    exclusiveMinimum: 0
    maximum: 0.5
    description: "a volume fraction for the Enskog theory: a number with 0 < phi <= 0.5"
  volume_fraction_md:
    type: number
    exclusiveMinimum: 0
    maximum: 0.3
    description: "a volume fraction the EDMD engine runs: a number with 0 < phi <= 0.3"
  phi_grid:
    description: >-
      a grid of volume fractions (each 0 < phi <= 0.5): a non-empty list of numbers, or
      {start, stop, num (>= 1), spacing: linear|log}
    anyOf:
      - type: array
        minItems: 1
        items: {$ref: "#/$defs/volume_fraction_theory"}
      - type: object
        additionalProperties: false
        required: [start, stop, num]
        properties:
          start: {$ref: "#/$defs/volume_fraction_theory"}
          stop: {$ref: "#/$defs/volume_fraction_theory"}
          num: {type: integer, minimum: 1, description: "an integer >= 1"}
          spacing: {enum: [linear, log], default: linear, description: "'linear' or 'log'"}
  density_md_set:
    type: object
    additionalProperties: false
    required: [e1, e2, phi, gamma_dot]
    description: "a simulated set {e1, e2, phi, gamma_dot: [...], branches: [lower|upper|unique ...]}"
    properties:
      e1: {$ref: "#/$defs/restitution"}
      e2: {$ref: "#/$defs/restitution"}
      phi: {$ref: "#/$defs/volume_fraction_md"}
      gamma_dot:
        type: array
        description: "a list of shear rates gamma_dot* = gamma_dot d / v_c, each > 0 (may be empty)"
        items: {$ref: "#/$defs/positive"}
      branches:
        type: array
        minItems: 1
        uniqueItems: true
        default: [unique]
        description: >-
          a non-empty list of start states among 'lower', 'upper' (lowest / highest root of the
          Enskog theory) and 'unique' (the single root)
        items: {enum: [lower, upper, unique], description: "one of 'lower', 'upper', 'unique'"}

properties:
  phi:
    type: number
    exclusiveMinimum: 0
    maximum: 0.3
    default: 0.01
    description: "the volume fraction phi: a number with 0 < phi <= 0.3 (the theory is dilute)"
  simulate:
    type: boolean
    default: true
    description: "true or false: false draws theory only and schedules no simulation"
  numba_cache_dir:
    type: string
    default: .numba_cache
    description: "a directory (relative to the working directory) shared by all jobs' numba JIT cache"
  theory:
    type: object
    additionalProperties: false
    default: {}
    properties:
      T_min:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-3
        description: "the lowest temperature T* of the flow curves: a number > 0 (and < T_max)"
      T_max:
        type: number
        exclusiveMinimum: 0
        default: 1.0e+2
        description: "the highest temperature T* of the flow curves: a number > 0 (and > T_min)"
      n_T:
        type: integer
        minimum: 10
        maximum: 100000
        default: 400
        description: "the number of temperatures of a flow curve: an integer in [10, 100000]"
  fig1:
    type: object
    additionalProperties: false
    required: [sets]
    properties:
      sets:
        type: array
        minItems: 1
        maxItems: 4
        description: "1 to 4 restitution laws {e1, e2}, one column of panels each"
        items: {$ref: "#/$defs/e_set"}
  fig2:
    allOf: [{$ref: "#/$defs/e_set"}]
    description: "the restitution law {e1, e2} of the S-shaped flow curve"
  fig3:
    type: object
    additionalProperties: false
    required: [e2, e1]
    properties:
      e2: {$ref: "#/$defs/restitution"}
      e1: {$ref: "#/$defs/e_grid"}
      fold_line_e1: {$ref: "#/$defs/e_grid"}
  fig4:
    type: object
    additionalProperties: false
    required: [e1, e2, boundary_e1]
    properties:
      e1: {$ref: "#/$defs/e_grid"}
      e2: {$ref: "#/$defs/e_grid"}
      boundary_e1: {$ref: "#/$defs/e_grid"}
  md:
    type: object
    additionalProperties: false
    default: {}
    description: "simulations: keys fig1, fig2 (overlaid on those figures), compare (engine comparison), warmup"
    properties:
      fig1: {$ref: "#/$defs/md_figure"}
      fig2: {$ref: "#/$defs/md_figure"}
      compare: {$ref: "#/$defs/md_compare"}
      checkpoint_every_s:
        type: [number, "null"]
        minimum: 0
        maximum: 1.0e+7
        default: 300
        description: >-
          a number of seconds with 0 <= checkpoint_every_s <= 1e7, or null (no checkpoints): each
          run writes its whole state to <result>.ckpt at this wall-time interval, so a job killed
          mid-run and started again continues where it was (to the same result)
      warmup:
        type: object
        additionalProperties: false
        default: {}
        description: "the tiny run that compiles each engine's numba kernels once, before the real runs"
        properties:
          n_particles: {type: integer, minimum: 2, default: 64, description: "an integer >= 2"}
          collisions_per_particle:
            type: number
            exclusiveMinimum: 0
            default: 2
            description: "a number > 0"
  scurve:
    type: object
    additionalProperties: false
    required: [e1, e2, ramp]
    description: >-
      the supplementary S-curve figure (theory): branch stability under rate and stress control
      and shear-rate ramps through the bistable window of the law {e1, e2}
    properties:
      e1: {$ref: "#/$defs/restitution"}
      e2: {$ref: "#/$defs/restitution"}
      ramp:
        type: object
        additionalProperties: false
        required: [gamma_dot_min, gamma_dot_max, rates]
        properties:
          kind:
            enum: [log, linear]
            default: log
            description: "'log' (rate = d ln gamma_dot*/dt*) or 'linear' (rate = d gamma_dot*/dt*)"
          gamma_dot_min:
            type: number
            exclusiveMinimum: 0
            description: >-
              the shear rate gamma_dot* where every ramp starts and ends: a number > 0, below the
              bistable window
          gamma_dot_max:
            type: number
            exclusiveMinimum: 0
            description: >-
              the shear rate gamma_dot* where every ramp turns: a number > gamma_dot_min, above the
              bistable window
          rates:
            type: array
            minItems: 1
            uniqueItems: true
            description: >-
              a non-empty list of distinct ramp rates, each > 0 (units v_c/d for kind 'log',
              v_c^2/d^2 for 'linear'): the rows of results/tables/ramp_jumps.csv
            items: {$ref: "#/$defs/positive"}
          loops:
            type: array
            uniqueItems: true
            default: []
            description: "a list of distinct ramp rates (each > 0) whose loops the figure draws"
            items: {$ref: "#/$defs/positive"}
          n_out:
            type: integer
            minimum: 10
            maximum: 100000
            default: 2001
            description: "states stored per sweep of a drawn loop: an integer in [10, 100000]"
      md:
        type: object
        additionalProperties: false
        required: [engines]
        description: >-
          simulated ramps (needs simulate: true) over scurve.ramp's range and kind, from the lower
          branch at gamma_dot_min: keys engines, seeds, t_settle, runtime_min, mem_mb
        properties:
          engines:
            type: object
            additionalProperties: false
            minProperties: 1
            description: "a mapping of engine (edmd, dsmc) to {n_particles, rates}"
            properties:
              edmd: {$ref: "#/$defs/ramp_engine"}
              dsmc: {$ref: "#/$defs/ramp_engine"}
          seeds:
            type: array
            minItems: 1
            uniqueItems: true
            default: [0]
            description: "a non-empty list of distinct integers >= 0"
            items: {type: integer, minimum: 0, description: "an integer >= 0"}
          t_settle:
            type: number
            minimum: 0
            default: 1000
            description: "time t* at gamma_dot_min before the ramp starts: a number >= 0"
          runtime_min:
            type: number
            exclusiveMinimum: 0
            default: 30
            description: "wall-time limit of one ramp job in minutes (cluster runs): a number > 0"
          mem_mb:
            type: integer
            minimum: 100
            default: 1000
            description: "memory of one ramp job in MB: an integer >= 100"
  density:
    type: object
    additionalProperties: false
    required: [phi, boundary_e1, window, flow_curve]
    description: >-
      finite density (Enskog theory, supplementary Fig. 5 and fig_density): keys phi, boundary_e1,
      window, flow_curve, md
    properties:
      phi:
        type: array
        minItems: 1
        uniqueItems: true
        description: "the volume fractions of Fig. 5(a): a non-empty list of numbers 0 < phi <= 0.5"
        items: {$ref: "#/$defs/volume_fraction_theory"}
      boundary_e1: {$ref: "#/$defs/e_grid"}
      window:
        type: object
        additionalProperties: false
        required: [e1, e2, phi]
        description: "the bistable window of one law {e1, e2} against a grid of phi (Fig. 5(b))"
        properties:
          e1: {$ref: "#/$defs/restitution"}
          e2: {$ref: "#/$defs/restitution"}
          phi: {$ref: "#/$defs/phi_grid"}
      flow_curve:
        type: object
        additionalProperties: false
        required: [e1, e2, phi]
        description: "eta*(gamma_dot*) of one law {e1, e2} at a few phi (fig_density)"
        properties:
          e1: {$ref: "#/$defs/restitution"}
          e2: {$ref: "#/$defs/restitution"}
          phi:
            type: array
            minItems: 1
            maxItems: 4
            uniqueItems: true
            description: "1 to 4 volume fractions, each 0 < phi <= 0.5"
            items: {$ref: "#/$defs/volume_fraction_theory"}
          n_T:
            type: integer
            minimum: 10
            maximum: 5000
            default: 200
            description: "the number of temperatures of a flow curve: an integer in [10, 5000]"
      md:
        type: object
        additionalProperties: false
        required: [sets]
        description: "EDMD symbols of fig_density, started from the Enskog theory at the set's phi"
        properties:
          n_particles:
            type: integer
            minimum: 2
            default: 1000
            description: "an integer >= 2"
          collisions_per_particle:
            type: number
            exclusiveMinimum: 0
            default: 1500
            description: "a number > 0 (total collisions per particle of one run, transient included)"
          seeds:
            type: array
            minItems: 1
            uniqueItems: true
            default: [0]
            description: "a non-empty list of distinct integers >= 0"
            items: {type: integer, minimum: 0, description: "an integer >= 0"}
          runtime_min:
            type: number
            exclusiveMinimum: 0
            default: 60
            description: "a number > 0: wall-time request of one run in minutes (cluster schedulers)"
          mem_mb:
            type: integer
            minimum: 100
            default: 1000
            description: "an integer >= 100: memory request of one run in MB"
          sets:
            type: array
            description: "a list of simulated sets (may be empty: no simulation symbols)"
            items: {$ref: "#/$defs/density_md_set"}
