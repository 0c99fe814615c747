"""Rerun recordings of the simulated cases (issue 6 §1): one ``.rrd`` per case,
and one of several cases side by side (``comparison.rrd``, issue 27).

See :mod:`pipeline.recordings.recording` and ``docs/recordings.md``; the options are
:class:`pipeline.options.RecordingOptions`.
"""

from .comparison import write_comparison
from .recording import RecordingSummary, write_recording

__all__ = ["RecordingSummary", "write_comparison", "write_recording"]
