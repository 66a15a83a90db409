"""The real lab's tools: calibration, mouth tracking, the scale's protocol, the tag camera.

The tag camera (:mod:`.tag_camera`) needs OpenCV and is imported by name, not here."""

from .calibration import glass_from_mouth, pivot_calibration
from .config import LabSetup, load_lab_setup
from .mouth_tracking import TrackingMonitor, load_mouth_offset
from .scale_protocol import LineProtocol, LineSplitter, protocol_from_options

__all__ = ['LabSetup', 'load_lab_setup', 'pivot_calibration', 'glass_from_mouth', 'TrackingMonitor',
           'load_mouth_offset', 'LineProtocol', 'LineSplitter', 'protocol_from_options']
