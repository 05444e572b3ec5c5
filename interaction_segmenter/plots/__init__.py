"""Plots for a quick look at simulated demonstrations and analysis results (matplotlib, Agg)."""
