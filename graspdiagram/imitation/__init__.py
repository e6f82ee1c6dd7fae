"""Seed 000's imitation method as the robot runs it: the diagram (diagram.py) and its models
(models.py), the task supervisor, grasp transfer and clearance, the motion system, the Registrar,
the messages they exchange, and the meshcat view of what the robot does. The sessions that drive
it (the simulated person, the console) are the harness's (graspdiagram/harness)."""
