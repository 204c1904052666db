"""Scene stage: a protocol resolved against a parameter set and a model level, checked."""
