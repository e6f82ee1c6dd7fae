"""The single-demonstration method (seed 001): demonstrate once, train in seconds, servo, grasp.

pipeline.py: the configuration, crop sets, Reptile initialisation and training of one network.
diagram.py: the method as ONE diagram (demonstrate -> background training -> attempts).
supervisor.py, monitor.py, trainer.py: its supervisor, attempt judge and background training.
operator.py, runner.py: the scripted operator and the simulated run around the diagram.
session.py: the `graspdiagram demo --method single-demo` flow with the object store.
teleop.py: a human demonstrates with meshcat sliders and buttons.
"""
