"""Figures and measurements made from trained checkpoints and evaluation logs."""
