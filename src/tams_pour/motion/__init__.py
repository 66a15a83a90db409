"""Recorded human motions: recording contract, motions, extraction, analysis, smoothing, colours."""
