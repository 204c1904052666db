"""Solver stage: method registry (:mod:`.methods`) and the stage driver (:mod:`.stage`)."""
