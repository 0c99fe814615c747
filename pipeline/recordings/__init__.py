"""Rerun recordings of the simulated cases (issue 6 §1): one ``.rrd`` per case.

See :mod:`pipeline.recordings.recording` and ``docs/recordings.md``.
"""

from .recording import RecordingOptions, RecordingSummary, write_recording

__all__ = ["RecordingOptions", "RecordingSummary", "write_recording"]
