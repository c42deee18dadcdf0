"""flynn: a reproducible pipeline for FLYNN (Wang & Chen), a fly-connectome RNN for navigation."""

__version__ = "0.1.0"
