"""Experiments: figures, evaluation runs and the main demo job."""
