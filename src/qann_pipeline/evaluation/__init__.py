"""Evaluation: the method registry, every method on unseen worlds, the statistics and the claims' verdicts;
the diagnoses of the Q-ANN's readings and of the table's copy."""
