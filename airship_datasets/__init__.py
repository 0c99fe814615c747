"""Synthetic ANSYS FSI datasets of flexible airships: the project's dataset generator.

Writes, in exactly the files an ANSYS user exports (Fluent report files, Mechanical
text exports, a manifest), stand-ins for FSI data that is not public: the shipped
``reference`` dataset (the paper's vehicle, :mod:`airship_datasets.generate`) and
``skyship_b`` (:mod:`airship_datasets.second`). It is a package beside ``pipeline``,
not inside it: the pipeline's stages neither import it nor hash it, so a change to the
generator reruns nothing (docs/reference_dataset.md).

Command line: ``python -m airship_datasets {reference,skyship_b} [--out-dir ...]``.
"""

__version__ = "0.1.0"
