"""Counterfactual training of the navigation policy (seed 003): interpolated observations and re-rendered houses."""
