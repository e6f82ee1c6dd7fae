"""The harness that drives and judges a run, apart from the robot: what a person, a lab or a
bench does around the robot's diagram. The robot's packages (imitation/, single_demo/ and the
layers below them) never import it (tests/test_layering.py).

world.py: where the objects lie and who moves them (simulated, hwsim in another process, a lab).
imitation_session.py, imitation_setup.py, imitation_demo.py, console.py: the imitation method's
  sessions (the simulated person's, the console's on a real arm) and the demo's script.
single_demo_runner.py, rehearsal.py, single_demo_demo.py, operator.py, teleop.py: the
  single-demo method's runner, its rehearsals against hwsim, the demo, the scripted operator and
  the meshcat operator.
scenarios.py: the table scenario the sessions run in. timing.py: compute time of the models.
"""
