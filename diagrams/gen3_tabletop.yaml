# Kinova Gen3 (Robotiq 2F-85-like gripper, wrist vision module) over a table with three objects.
arm: gen3
objects:
  - name: toy_car
  - name: spoon
  - name: duck_toy
placement:
  seed: 3
camera:
  fps: 10
