"""Hand landmarks: MediaPipe on real images, the simulated hand in sim, one output type."""
