"""Check a pipeline run: the four figures exist (PDF and PNG, non-empty) and every table is finite.

Usage: python .ci/check_outputs.py RESULTS_DIR
"""
import sys
from pathlib import Path

import numpy as np
import pandas as pd

root = Path(sys.argv[1] if len(sys.argv) > 1 else "results")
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
    df = pd.read_csv(t)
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
if problems:
    print("\n".join(problems))
    sys.exit(1)
print("all outputs present and finite")
