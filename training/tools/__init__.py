"""Measuring and inspection tools of the training code (python3 -m training.tools.NAME)."""
