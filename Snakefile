# Servo-elastic analysis of a flexible airship from ANSYS FSI exports.
# This file is an index: configuration, validation, the stage rules, the targets.
import sys
from pathlib import Path

from snakemake.utils import min_version, validate

min_version("9.0")

# the package beside the workflow (the repository's pipeline/) before an installed one, as
# for the jobs (`python -m pipeline` from the repository's root); a copy of the workflow
# without it (the tests' runs) uses the installed package
sys.path.insert(0, str(Path(workflow.basedir)))


configfile: "config.yaml"


report: "workflow/report/workflow.rst"


validate(config, "workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/ingest.smk"
include: "workflow/rules/fit.smk"
include: "workflow/rules/sim.smk"
include: "workflow/rules/metrics.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/compare.smk"
include: "workflow/rules/recordings.smk"
include: "workflow/rules/sweeps.smk"
include: "workflow/rules/roa.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/answer.smk"


rule all:
    default_target: True
    input:
        all_targets(),
    message:
        "all"
