"""The real lab's tools: calibration, mouth tracking, the scale's protocol, the tag camera."""
