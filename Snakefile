# Servo-elastic analysis of a flexible airship from ANSYS FSI exports.
# This file is an index: configuration, validation, the stage rules, the targets.
from snakemake.utils import min_version, validate

min_version("9.0")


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
