"""Rerun recordings of the simulated cases (issue 6 §1): one ``.rrd`` per case.

See :mod:`pipeline.recordings.recording` and ``docs/recordings.md``; the options are
:class:`pipeline.options.RecordingOptions`.
"""

from .recording import RecordingSummary, write_recording

__all__ = ["RecordingSummary", "write_recording"]
