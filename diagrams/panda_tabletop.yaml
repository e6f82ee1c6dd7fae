# Franka Panda (Franka Hand, wrist RealSense D435) over a table with three household objects.
# Objects without a pose are placed at random in placement.workspace, from placement.seed.
arm: panda
objects:
  - name: small_box
    pose: {xyz: [0.50, 0.10, 0.0], rpy_deg: [0, 0, 30]}
  - name: screwdriver
  - name: mug
placement:
  seed: 7
camera:
  width: 640
  height: 480
  fov_y_deg: 42
  fps: 10
time_step: 0.002
control_period: 0.01
