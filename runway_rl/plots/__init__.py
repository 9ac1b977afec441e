"""Figures: learning curves, trajectory plots, baseline comparison, animation."""
