"""The simulated world's stand-ins for what a person and a real camera provide.

hand.py: the simulated person's hand, posed to pinch an object. scenes.py: seeded cluttered
tabletop scenes with ground-truth labels (for segmenters). demonstration.py: the two
registration images of a simulated demonstration. They render through the station's scene,
so they sit above station/ and perception/ and below the benches and commands that use them.
"""
