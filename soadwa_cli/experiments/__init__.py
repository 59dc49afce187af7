"""Experiments: configs and their schema, the algorithm registry, the trial runner."""
