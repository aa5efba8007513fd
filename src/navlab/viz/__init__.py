"""Figures and (with the ``viz`` extra) live view and recordings."""

from navlab.viz.figures import drift_figure, save_figure

__all__ = ["drift_figure", "save_figure"]
