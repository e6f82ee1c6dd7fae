"""Segmenters behind one interface: the weight-free tabletop default, and SAM from a checkpoint."""
