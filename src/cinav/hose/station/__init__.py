"""The hose control station: the control program and GUI of thesis C.4.3 (figure C.18).

C.4.3: "A GUI provided access to the configuration of a image acquisition device which provided
global perception. Several parameters of the control heuristic could be changed on-line
through the GUI, and the current state of the system was shown in a window (figure C.18)."
``cinav hose station`` is that program as a local web app, over the simulator
(:class:`~cinav.hose.loop.HoseLoop`) or the real rig (:class:`~cinav.hose.loop.RigLoop`: a
global camera and SR1 robots on the radio's serial port), both stepped by the same
:meth:`~cinav.hose.loop.FrameLoop.step` as ``cinav hose simulate``.

- ``core``: :class:`Station`, the control thread, the pages' bounded queues, messages, recording;
- ``params``: the pydantic models of the page's messages and on-line parameters;
- ``calibration``: the camera model from 4 clicked floor corners;
- ``sources``: OpenCV cameras, streams and video files;
- ``recording``: MP4/GIF and the JSON-lines log, :class:`ReplayLoop`;
- ``app``: the FastAPI app and the page (``page.html``), imported only when serving (the
  ``station`` extra).
"""

from cinav.hose.station.calibration import CalibratedCamera, calibrate_floor
from cinav.hose.station.core import PageFrame, Station, Subscriber
from cinav.hose.station.recording import ReplayLoop, read_log
from cinav.hose.station.sources import open_source

__all__ = [
    "CalibratedCamera",
    "PageFrame",
    "ReplayLoop",
    "Station",
    "Subscriber",
    "calibrate_floor",
    "open_source",
    "read_log",
]
