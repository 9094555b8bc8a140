"""`snakemake` from the repository root takes ./Snakefile and applies profiles/default.

Snakemake looks for ./Snakefile before ./workflow/Snakefile, and for the workflow profile in
profiles/default relative to the working directory and to the Snakefile's directory only. This
asks Snakemake's own command-line parser (no workflow is run) what an argument-less call resolves
to, in the repository root.
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip("snakemake")

PROBE = """
import json, sys
from snakemake.api import resolve_snakefile
from snakemake.cli import parse_args
_, args = parse_args(sys.argv[1:])
print(json.dumps({"snakefile": str(resolve_snakefile(args.snakefile)), "cores": args.cores,
                  "keep_going": args.keep_going, "rerun_incomplete": args.rerun_incomplete}))
"""


def resolved(*argv):
    r = subprocess.run([sys.executable, "-c", PROBE, *argv], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1]), r.stderr


def test_root_snakefile_with_default_profile():
    args, log = resolved()
    assert args["snakefile"] == "Snakefile"
    assert "workflow specific profile profiles/default" in log
    assert args["cores"] == 2 and args["keep_going"] and args["rerun_incomplete"], args


def test_command_line_overrides_profile_and_none_disables_it():
    assert resolved("-c1")[0]["cores"] == 1
    args, log = resolved("--workflow-profile", "none")
    assert "profile" not in log
    assert args["cores"] is None and not args["keep_going"], args
