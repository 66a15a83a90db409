"""Recorded human motions: recording contract, motions, extraction, analysis, smoothing, colours."""

from .analysis import Selection, select
from .extraction import ExtractedMotion, ExtractionParams, extract_recording
from .motion import Motion, MotionMeta
from .recording import Configuration, Recording
from .smoothing import smooth

__all__ = ['Recording', 'Configuration', 'Motion', 'MotionMeta', 'ExtractionParams',
           'ExtractedMotion', 'extract_recording', 'Selection', 'select', 'smooth']
