"""Check a pipeline run: the four figures exist (PDF and PNG, non-empty) and every table is finite.

Usage: python .ci/check_outputs.py RESULTS_DIR [--report REPORT]

With --report, also check the file written by `snakemake --report REPORT`: an .html report is one
self-contained page with every result embedded as a base64 data URI, a .zip report holds the
files themselves; either must contain Figs. 1-4, byte for byte the PNGs under RESULTS_DIR/figures.
"""
import argparse
import base64
import re
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

FIGURES = [f"fig{k}.png" for k in range(1, 5)]
# how Snakemake's HTML reporter embeds a result: data:<mime>;charset=<enc>;filename=<name>;base64,...
DATA_URI = re.compile(r"data:image/png;charset=[^;\"]*;filename=([^;\"]+);base64,([A-Za-z0-9+/=]+)")


def report_problems(report: Path, figures: Path) -> list:
    """What is wrong with the report: a missing figure, or one that differs from the pipeline's."""
    if not report.is_file():
        return [f"no report file {report}"]
    embedded = {}
    if report.suffix == ".zip":
        with zipfile.ZipFile(report) as z:
            for name in z.namelist():
                embedded.setdefault(Path(name).name, []).append(z.read(name))
    else:
        for m in DATA_URI.finditer(report.read_text(encoding="utf-8")):
            embedded.setdefault(m.group(1), []).append(base64.b64decode(m.group(2)))
    out = []
    for name in FIGURES:
        want = (figures / name).read_bytes() if (figures / name).is_file() else None
        if name not in embedded:
            out.append(f"{report}: {name} is not in the report")
        elif want is not None and want not in embedded[name]:
            out.append(f"{report}: the {name} it holds is not {figures / name}")
    return out


ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("results", nargs="?", default="results", type=Path)
ap.add_argument("--report", type=Path, help="report written by snakemake --report")
args = ap.parse_args()
root = args.results
problems = []
for k in range(1, 5):
    for ext in ("pdf", "png"):
        f = root / "figures" / f"fig{k}.{ext}"
        if not f.is_file() or f.stat().st_size < 1000:
            problems.append(f"missing or empty figure: {f}")
tables = sorted(root.rglob("*.csv"))
if not tables:
    problems.append(f"no tables under {root}")
for t in tables:
    # flags are text (";"-joined, empty when a run has none): a table whose runs all have none is
    # not a numeric column of NaN
    df = pd.read_csv(t, dtype={"flags": str})
    if df.empty:
        # a flow curve without an S-shape has no fold points: its folds table is header-only
        if t.parent.name != "folds" or not len(df.columns):
            problems.append(f"empty table: {t}")
        continue
    num = df.select_dtypes("number")
    # NaN is allowed only in columns that say so by name (e.g. e2_critical where no boundary)
    for col in num.columns:
        vals = num[col].to_numpy(dtype=float)
        if np.isinf(vals).any() or (np.isnan(vals).all()):
            problems.append(f"{t}: column {col} has inf or is all NaN")
        elif np.isnan(vals).any() and not col.endswith(("_critical", "_err")):
            problems.append(f"{t}: column {col} has NaN")
    if not (t.with_name(t.name + ".meta.json")).is_file():
        problems.append(f"{t}: no provenance file {t.name}.meta.json")
print(f"checked {len(tables)} tables and 8 figure files under {root}")
if args.report:
    problems += report_problems(args.report, root / "figures")
    print(f"checked {args.report} for {', '.join(FIGURES)}")
if problems:
    print("\n".join(problems))
    sys.exit(1)
print("all outputs present and finite")
