# Engine overlays of the supplementary S-curve figure (workflow/rules/scurve.smk reads
# SCURVE_OVERLAYS through input functions): Fig. 2's stress-controlled runs, when the config has
# both md.fig2.stress and scurve for the same law. Included after scurve.smk.

if SCURVE and stress_jobs(config) and (fmt(SCURVE["e1"]), fmt(SCURVE["e2"])) == (
        fmt(config["fig2"]["e1"]), fmt(config["fig2"]["e2"])):
    SCURVE_OVERLAYS["stress"].append(STRESS_TABLE)
