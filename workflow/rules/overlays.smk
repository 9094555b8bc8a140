# Engine overlays of the supplementary S-curve figure (workflow/rules/scurve.smk reads
# SCURVE_OVERLAYS through input functions). Included after scurve.smk.
#
# * Fig. 2's stress-controlled runs, when the config has both md.fig2.stress and scurve for the
#   same law.
# * Simulated shear-rate ramps (scurve.md): one job per (engine, rate, seed) over scurve.ramp's
#   range and kind, joined into results/tables/md_ramp_{jumps,loops}.csv; the figure draws their
#   loops (T* and eta* against the instantaneous gamma_dot*) with the theory's under the same ramp
#   (scurve_ramps draws its loop at every simulated rate) and their jump delays.

if SCURVE and stress_jobs(config) and (fmt(SCURVE["e1"]), fmt(SCURVE["e2"])) == (
        fmt(config["fig2"]["e1"]), fmt(config["fig2"]["e2"])):
    SCURVE_OVERLAYS["stress"].append(STRESS_TABLE)

RAMP_JOBS = scurve_ramp_jobs(config)
RAMP_WINDOW = 0.002  # ln gamma_dot width of a loop block: twice the ramp's staircase step (1e-3)
RAMP_TABLES = {"jumps": "results/tables/md_ramp_jumps.csv",
               "loops": "results/tables/md_ramp_loops.csv"}


def ramp_result_path(job):
    return "results/md/scurve_ramp/{engine}/e1_{e1}_e2_{e2}/rate_{rate}_s{seed}.json".format(**job)


if RAMP_JOBS:
    SCURVE_OVERLAYS["ramp_jumps"].append(RAMP_TABLES["jumps"])
    SCURVE_OVERLAYS["ramp_loops"].append(RAMP_TABLES["loops"])

    rule run_ramp_md:
        """One simulated shear-rate ramp up and back down through the bistable window
        (granshear.<engine>.run_ramp), from Grad's lower branch at gamma_dot_min."""
        input:
            warm=ancient("results/md/warmup/{engine}.done"),
        output:
            "results/md/scurve_ramp/{engine}/e1_{e1}_e2_{e2}/rate_{rate}_s{seed}.json",
        wildcard_constraints:
            rate=r"[0-9.e+-]+",
        params:
            phi=PHI,
            kind=SCURVE["ramp"].get("kind", "log"),
            gamma_dot_min=SCURVE["ramp"]["gamma_dot_min"],
            gamma_dot_max=SCURVE["ramp"]["gamma_dot_max"],
            n_particles=lambda wc: SCURVE["md"]["engines"][wc.engine]["n_particles"],
            t_settle=SCURVE["md"].get("t_settle", 1000.0),
            window=RAMP_WINDOW,
        log:
            "results/logs/md/scurve_ramp/{engine}/e1_{e1}_e2_{e2}/rate_{rate}_s{seed}.log",
        threads: 1
        resources:
            mem_mb=SCURVE["md"].get("mem_mb", 1000),
            runtime=lambda wc, attempt: SCURVE["md"].get("runtime_min", 30) * attempt,
        script:
            "../scripts/run_ramp.py"

    rule join_ramp:
        """The simulated ramps' jumps (one row per run and sweep) and block-averaged loops."""
        input:
            [ramp_result_path(job) for job in RAMP_JOBS],
        output:
            **RAMP_TABLES,
        log:
            "results/logs/md/join_scurve_ramp.log",
        threads: 1
        resources:
            mem_mb=500,
            runtime=5,
        script:
            "../scripts/join_ramp.py"
