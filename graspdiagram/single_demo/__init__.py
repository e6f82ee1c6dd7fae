"""The single-demonstration method (seed 001): demonstrate once, train in seconds, servo, grasp.

pipeline.py: the configuration, crop sets, Reptile initialisation and training of one network.
diagram.py: the method as ONE diagram (demonstrate -> background training -> attempts).
supervisor.py, monitor.py, trainer.py: its supervisor, the robot's own verdict on an attempt,
and background training. The runs around it (the scripted and meshcat operators, the runner,
the rehearsals, the demo) are the harness's (graspdiagram/harness).
"""
