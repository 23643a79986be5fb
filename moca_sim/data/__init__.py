"""Datasets in ALFRED's format: run-length masks, trajectory files, readers (writer and driver to come)."""
