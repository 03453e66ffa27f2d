"""Measuring a checkpoint: reconstruction and editing fidelity against exact ground truth."""
