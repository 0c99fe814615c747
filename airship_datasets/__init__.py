"""Synthetic ANSYS FSI datasets of flexible airships: the project's dataset generator.

Writes, in exactly the files an ANSYS user exports (Fluent report files, Mechanical
text exports, a manifest), stand-ins for FSI data that is not public: the shipped
``reference`` dataset (the paper's vehicle, :mod:`airship_datasets.generate`) and
``skyship_b`` (:mod:`airship_datasets.second`), ``lowalt_a`` (a low-altitude vehicle,
:mod:`airship_datasets.third`), and any number of plausible random
vehicles drawn from a seed (:mod:`airship_datasets.vehicles`). It is a package beside ``pipeline``,
not inside it: the pipeline's stages neither import it nor hash it, so a change to the
generator reruns nothing (docs/reference_dataset.md).

Command line: ``python -m airship_datasets {reference,skyship_b,lowalt_a} [--out-dir ...]``,
``python -m airship_datasets vehicle --seed N --out-dir DIR``.
"""

__version__ = "0.1.0"
