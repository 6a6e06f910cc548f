"""Hydra multirun sweeps of the whole chain: the job runner, the stage cache, the tuning rule, the
sweep and study pages."""
